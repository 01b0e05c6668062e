//! `sdfmarch stability`: renders the stiff and extreme scenes on the GPU (f32, f64) and the CPU
//! (f32, f64) and reports per case NaN/Inf pixels, holes against the CPU f64 reference, rays out
//! of steps, overshoots, normal fallbacks and GPU-against-CPU agreement, as a table and JSON.

use super::print::say;
use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::{
    DeviceArg, ValidationArg, exit_on_validation_problems, gpu_options, parse_size, parse_workgroup,
};
use sdfmarch::render::VulkanRenderer;
use sdfmarch::report::stability::{self, Options};

/// Flags of `sdfmarch stability`.
#[derive(clap::Args)]
pub struct StabilityArgs {
    #[command(flatten)]
    device: DeviceArg,
    /// Render on the CPU only (no Vulkan device: no GPU runs, agreement or trig study).
    #[arg(long, conflicts_with = "device")]
    cpu_only: bool,
    /// A folder of cases (its *.ron files, or those of its stiff/ and extreme/ subfolders)
    /// instead of the built-in suite (scenes/stiff and scenes/extreme).
    #[arg(long, value_name = "DIR")]
    scenes: Option<PathBuf>,
    /// Only this case (its name or group/name), or the cases whose group/name contains this
    /// text (repeatable).
    #[arg(long = "case", value_name = "TEXT")]
    cases: Vec<String>,
    /// Image size, WxH (the suite's hit epsilons are chosen for 97x61).
    #[arg(long, default_value = "97x61", value_parser = parse_size)]
    size: (u32, u32),
    /// Workgroup size XxY of the GPU renders.
    #[arg(long, default_value = "8x8", value_parser = parse_workgroup)]
    workgroup: (u32, u32),
    /// Skip the runs with Lipschitz handling off.
    #[arg(long)]
    no_lipschitz_off: bool,
    /// Do not judge the renders against the independent oracle (faster; no ghost check).
    #[arg(long)]
    no_oracle: bool,
    #[command(flatten)]
    validation: ValidationArg,
    /// Write the report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Exit with status 1 when a property of the suite fails (NaN/Inf pixels, ghost pixels
    /// against the oracle, holes in a stiff case, far cases out of steps, GPU/CPU
    /// disagreement); the failures are printed. Errors of the tool exit with 2, validation
    /// problems with 3.
    #[arg(long)]
    check: bool,
}

/// Runs `sdfmarch stability`.
pub fn run(args: StabilityArgs) -> Result<()> {
    if let Some(path) = &args.json {
        sdfmarch::frame::output::check_file_writable(path).context("--json")?;
    }
    let validation = args.validation.on();
    let mut cases = match &args.scenes {
        Some(dir) => stability::suite_in(dir)?,
        None => stability::builtin_suite().context("loading the built-in suite")?,
    };
    if !args.cases.is_empty() {
        // A text that names a case exactly (name or group/name) selects it alone; others select
        // every case whose group/name contains them.
        let exact = |c: &stability::Case, f: &str| c.name == f || c.id() == f;
        let matches = |c: &stability::Case, f: &str| {
            if cases.iter().any(|o| exact(o, f)) {
                exact(c, f)
            } else {
                c.id().contains(f)
            }
        };
        let keep: Vec<bool> = cases
            .iter()
            .map(|c| args.cases.iter().any(|f| matches(c, f)))
            .collect();
        let mut keep = keep.into_iter();
        cases.retain(|_| keep.next().unwrap_or(false));
        if cases.is_empty() {
            anyhow::bail!(
                "--case {}: no case matches (cases are named group/name, e.g. stiff/twist_l20)",
                args.cases.join(", ")
            );
        }
    }
    let renderer = if args.cpu_only {
        None
    } else {
        Some(
            VulkanRenderer::new(&gpu_options(&args.device, args.validation))
                .context("opening the Vulkan device (use --cpu-only to run without one)")?,
        )
    };
    let options = Options {
        width: args.size.0,
        height: args.size.1,
        lipschitz_off: !args.no_lipschitz_off,
        workgroup: [args.workgroup.0, args.workgroup.1],
        oracle: !args.no_oracle,
    };
    let report = stability::run_suite(&cases, &options, renderer.as_ref(), &mut |i, n, id| {
        say!("[{}/{n}] {id}", i + 1)
    })?;
    // With `--json -` the JSON is the standard output and the table goes to stderr; the JSON
    // file is written even when the table cannot be.
    let table = super::print::Lines::new(args.json.as_deref().is_some_and(super::print::is_stdout));
    table.text(&report.table());
    if let Some(path) = &args.json {
        let json = report.to_json();
        sdfmarch::frame::output::write_file_atomic(path, &json)
            .with_context(|| format!("writing {}", path.display()))?;
        if !super::print::is_stdout(path) {
            say!("wrote {}", path.display());
        }
    }
    table.finish()?;
    if let Some(r) = &renderer {
        if validation {
            let problems: Vec<String> = r
                .context()
                .validation_log()
                .problems()
                .iter()
                .map(|m| m.to_string())
                .collect();
            exit_on_validation_problems(None, &problems);
        }
    }
    if args.check {
        let failures = report.failures();
        if !failures.is_empty() {
            for f in &failures {
                say!("FAIL {f}");
            }
            return Err(super::exit::check_failed(format!(
                "{} properties of the suite fail",
                failures.len()
            )));
        }
        say!("every property holds");
    }
    Ok(())
}
