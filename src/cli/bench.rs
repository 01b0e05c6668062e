//! `sdfmarch bench`: rays per second of the Vulkan kernels (specialised, all-features, naive), the
//! CPU reference, a hand-written baseline kernel and its hand-written scalar Rust port, measured
//! in one run on this machine, every
//! runner's picture judged by the oracle, with the ratios, compile times, the cached second
//! render and the project's targets.

use super::print::say;
use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::{
    DeviceArg, ValidationArg, exit_on_validation_problems, gpu_options, parse_size, parse_tile,
    parse_workgroup,
};
use sdfmarch::report::bench::{self, BenchSpec};

/// Flags of `sdfmarch bench`.
#[derive(clap::Args)]
pub struct BenchArgs {
    /// Image size of the seed scene, WxH.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    size: (u32, u32),
    /// Image size of the scaled scenes, WxH.
    #[arg(long, default_value = "512x384", value_parser = parse_size)]
    scaled_size: (u32, u32),
    /// Primitive counts of the scaled scenes (squares), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,16,256,4096")]
    primitives: Vec<u32>,
    /// Leave out the seed scene (and its compile measurement; the largest scaled scene has its
    /// own).
    #[arg(long)]
    no_seed: bool,
    /// Leave out the CPU reference and the hand-written rust port.
    #[arg(long)]
    no_cpu: bool,
    /// Width at which the oracle judges every runner's picture (the seed and scenes of up to 16
    /// primitives; halved per 16× more primitives; never wider than the case). A runner whose
    /// picture it calls wrong fails its case.
    #[arg(long, default_value_t = bench::ORACLE_WIDTH)]
    oracle_width: u32,
    /// Timed renders per runner and case (after one untimed render).
    #[arg(long, default_value = "3")]
    repeats: usize,
    /// Runs of the compile measurement per scene: each a new `render` process with empty caches
    /// and a second on the cache folder it filled; the targets take the runs' medians.
    #[arg(long, default_value_t = bench::COMPILE_RUNS)]
    compile_runs: usize,
    /// Workgroup size XxY of every Vulkan kernel.
    #[arg(long, default_value = "8x8", value_parser = parse_workgroup)]
    workgroup: (u32, u32),
    /// Tile size WxH of the generated kernels' renders.
    #[arg(long, default_value = "256x256", value_parser = parse_tile)]
    tile: (u32, u32),
    #[command(flatten)]
    device: DeviceArg,
    #[command(flatten)]
    validation: ValidationArg,
    /// Write the report as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
    /// Exit with status 1 when a target is missed (they are printed either way; 2 is an error
    /// of the tool, 3 validation problems).
    #[arg(long)]
    check: bool,
}

/// Runs `sdfmarch bench`.
pub fn run(args: BenchArgs) -> Result<()> {
    if let Some(path) = &args.json {
        sdfmarch::frame::output::check_file_writable(path).context("--json")?;
    }
    let spec = BenchSpec {
        seed_size: (!args.no_seed).then_some(args.size),
        scaled_size: args.scaled_size,
        primitives: args.primitives.clone(),
        repeats: args.repeats,
        compile_runs: args.compile_runs,
        workgroup: [args.workgroup.0, args.workgroup.1],
        tile: [args.tile.0, args.tile.1],
        cpu: !args.no_cpu,
        oracle_width: args.oracle_width,
        gpu: gpu_options(&args.device, args.validation),
    };
    spec.validate()?;
    // The compile measurement needs empty caches: a private scratch folder (0700, random
    // name), removed afterwards and on SIGINT/SIGTERM.
    let cache = sdfmarch::files::scratch_dir("sdfmarch-bench")?;
    let mut status = BenchStatus::new();
    // The compile measurement runs `render` in new processes of this very binary.
    let exe = std::env::current_exe().context("the compile measurement: this program's path")?;
    let process = bench::RenderProcess::new(exe);
    let result = bench::run(&spec, (&process, cache.path()), &mut |what| {
        status.say(what)
    });
    status.finish();
    drop(cache);
    let report = result.context("bench")?;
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
    if spec.gpu.validation {
        exit_on_validation_problems(None, &report.validation_problems);
    }
    if args.check && !report.targets_met() {
        let missed: Vec<String> = report
            .targets
            .iter()
            .filter(|t| !t.met)
            .map(|t| format!("{}: {:.2} (bound {:.2})", t.what, t.value, t.bound))
            .collect();
        for m in &missed {
            say!("MISSED {m}");
        }
        return Err(super::exit::check_failed(format!(
            "{} of {} targets missed",
            missed.len(),
            report.targets.len()
        )));
    }
    Ok(())
}

/// What the bench is doing, on the standard error: on a terminal one spinner line with the
/// current step (each sample's), elsewhere (a log, a pipe) one line per case as it starts, so
/// a log is not a line per timed render.
struct BenchStatus {
    spinner: indicatif::ProgressBar,
    terminal: bool,
    case: String,
}

impl BenchStatus {
    fn new() -> BenchStatus {
        use std::io::IsTerminal;
        BenchStatus {
            spinner: super::progress::Progress::spinner("bench: starting".into()),
            terminal: std::io::stderr().is_terminal(),
            case: String::new(),
        }
    }

    fn say(&mut self, what: &str) {
        let case = what.split(':').next().unwrap_or_default();
        if !self.terminal && case != self.case {
            say!("{what}");
        }
        self.case = case.to_string();
        self.spinner.set_message(what.to_string());
    }

    fn finish(&self) {
        self.spinner.finish_and_clear();
    }
}
