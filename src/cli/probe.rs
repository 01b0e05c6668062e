//! `sdfmarch probe`: the device's builtins against f64 and the Vulkan specification, `precise`
//! against contraction, subnormals and the loop limiter (`report::probe`), as a table and JSON.

use super::print::say;
use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::{DeviceArg, ValidationArg, exit_on_validation_problems, gpu_options};
use sdfmarch::render::{Context, teardown};
use sdfmarch::report::probe;

/// Flags of `sdfmarch probe`.
#[derive(clap::Args)]
#[command(
    after_help = "EXIT STATUS: 0 done (with --check: everything within the \
specification); 1 with --check, a builtin beyond its bound or `precise` not blocking \
contraction; 2 the tool failed (no device, an unwritable --json); 3 with validation on, the \
layer reported warnings or errors."
)]
pub struct ProbeArgs {
    #[command(flatten)]
    device: DeviceArg,
    #[command(flatten)]
    validation: ValidationArg,
    /// Write the report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Exit with status 1 when something is out of spec (it is printed either way).
    #[arg(long)]
    check: bool,
}

/// Runs `sdfmarch probe`.
pub fn run(args: ProbeArgs) -> Result<()> {
    if let Some(path) = &args.json {
        sdfmarch::frame::output::check_file_writable(path).context("--json")?;
    }
    let options = gpu_options(&args.device, args.validation);
    let ctx = Context::new(&options).context("opening the Vulkan device")?;
    let result = probe::probe(&ctx, &mut |what| say!("probing {what}"));
    let clean = teardown(ctx);
    let report = result?;
    // With `--json -` the JSON is the standard output and the table goes to stderr; the JSON
    // file is written even when the table cannot be.
    let table = super::print::Lines::new(args.json.as_deref().is_some_and(super::print::is_stdout));
    table.text(&probe::table(&report));
    if let Some(path) = &args.json {
        sdfmarch::frame::output::write_file_atomic(path, probe::to_json(&report))
            .with_context(|| format!("writing {}", path.display()))?;
        if !super::print::is_stdout(path) {
            say!("wrote {}", path.display());
        }
    }
    table.finish()?;
    if options.validation {
        let mut problems: Vec<String> = clean
            .problems
            .iter()
            .filter(|m| m.severity >= sdfmarch::render::Severity::Warning)
            .map(|m| m.to_string())
            .collect();
        if !clean.leaked.is_empty() {
            problems.push(format!("Vulkan objects leaked at teardown: {clean}"));
        }
        exit_on_validation_problems(Some(clean.messages), &problems);
    }
    let bad = report.out_of_spec();
    if args.check && !bad.is_empty() {
        return Err(super::exit::check_failed(format!(
            "{} on {}: {} out of spec (see the table)",
            report.device.device.name,
            report.device.device.driver_info,
            bad.len()
        )));
    }
    Ok(())
}
