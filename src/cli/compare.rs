//! `sdfmarch compare`: one scene on several Vulkan devices/drivers and the CPU reference, every
//! pair diffed; a table, heat maps, a contact sheet and a JSON report; thresholds give the exit
//! status (0 pass, 1 fail, 2 error).

use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::{KernelArg, SceneArg, ValidationArg, parse_size, parse_tile, parse_workgroup};
use sdfmarch::Precision;
use sdfmarch::report::common::plot;
use sdfmarch::report::compare::{self, CompareSettings, DEFAULT_TOLERANCE, Side, Thresholds};

/// Exit status when every pair is within the thresholds.
const EXIT_PASS: i32 = 0;
/// Exit status when a pair exceeds a threshold.
const EXIT_FAIL: i32 = 1;
/// Exit status for every other error (bad arguments, a side that cannot render, I/O).
const EXIT_ERROR: i32 = 2;
/// Exit status when the validation layer reported warnings or errors on a side (or a side
/// leaked Vulkan objects), as `render` does.
const EXIT_VALIDATION: i32 = 3;

const AFTER_HELP: &str = "\
SIDES ([LABEL=]SPEC):
  cpu, cpu:f32, cpu:f64        the CPU reference (cpu: in --precision)
  vulkan                       the default Vulkan device
  vulkan:DEVICE                a Vulkan device by index or (part of) its name
  icd:MANIFEST.json[:DEVICE]   a Vulkan driver by its ICD manifest, rendered in a child process
                               with VK_DRIVER_FILES and VK_ICD_FILENAMES set to it
  env:K=V[,K=V...]:SPEC        SPEC in a child process with extra environment
                               (values cannot contain ':' or ',')
  LABEL= names the side (no ':' or '=' in it), e.g. lvp128=env:LP_NATIVE_VECTOR_WIDTH=128:vulkan

Every side renders the same scene, size and settings; every pair (A before B) is diffed.

OUTPUT (in --out): diff-A-B.png per pair, contact-sheet.png, compare.json.

EXIT STATUS: 0 every pair within --max-rmse and --max-interior-pixels; 1 a pair exceeds one;
2 any other error (bad arguments, a side that fails to render, an unwritable output);
3 with validation on (--validation or SDFMARCH_VALIDATION=1), the layer reported warnings or
errors on a side, or a side leaked Vulkan objects (the report is written first).";

/// Flags of `sdfmarch compare`.
#[derive(clap::Args)]
#[command(after_help = AFTER_HELP)]
pub struct CompareArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// A side to render and compare (give two or more); see SIDES below.
    #[arg(long = "side", value_name = "SIDE")]
    sides: Vec<String>,
    /// Image size, WxH (the same on every side).
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    size: (u32, u32),
    /// Precision of the Vulkan sides and of `cpu` sides that name none.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    #[command(flatten)]
    kernel: KernelArg,
    /// Tile size WxH of the Vulkan sides.
    #[arg(long, default_value = "256x256", value_parser = parse_tile)]
    tile: (u32, u32),
    /// Workgroup size XxY of the Vulkan sides.
    #[arg(long, default_value = "8x8", value_parser = parse_workgroup)]
    workgroup: (u32, u32),
    #[command(flatten)]
    validation: ValidationArg,
    /// Interior tolerance: the largest linear RGB channel difference at which a pixel that
    /// hits the same material on both sides (or misses on both) still agrees.
    #[arg(long, default_value_t = DEFAULT_TOLERANCE)]
    tolerance: f32,
    /// Fail (exit 1) when a pair's RMSE over linear RGB exceeds this.
    #[arg(long, value_name = "X")]
    max_rmse: Option<f64>,
    /// Fail (exit 1) when a pair has more interior pixels beyond the tolerance than this.
    #[arg(long, value_name = "N")]
    max_interior_pixels: Option<usize>,
    /// Folder for the heat maps, the contact sheet and compare.json.
    #[arg(short, long, default_value = "compare-out")]
    out: PathBuf,
    /// Difference at the top of the heat maps' ramp (default: each pair's largest interior
    /// difference).
    #[arg(long, value_name = "X")]
    heat_scale: Option<f32>,
    /// Internal: render one side of a parent `compare` (a job file it wrote).
    #[arg(long, hide = true, value_name = "FILE")]
    child_job: Option<PathBuf>,
}

/// What a comparison found.
enum Verdict {
    Pass,
    Fail,
    /// Validation problems or leaks, one line per side.
    Unclean(Vec<String>),
}

/// Runs `sdfmarch compare`; exits the process with its status (0 pass, 1 fail, 2 error,
/// 3 validation problems).
pub fn run(args: CompareArgs) -> Result<()> {
    let result = match &args.child_job {
        Some(job) => compare::run_child_job(job)
            .map(|()| Verdict::Pass)
            .map_err(anyhow::Error::from),
        None => run_compare(&args),
    };
    match result {
        Ok(Verdict::Pass) => std::process::exit(EXIT_PASS),
        Ok(Verdict::Fail) => std::process::exit(EXIT_FAIL),
        Ok(Verdict::Unclean(lines)) => {
            for l in lines {
                eprintln!("error: {l}");
            }
            std::process::exit(EXIT_VALIDATION)
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            std::process::exit(EXIT_ERROR)
        }
    }
}

/// Renders, compares, writes and prints.
fn run_compare(args: &CompareArgs) -> Result<Verdict> {
    if let Some(x) = args.max_rmse
        && !(x >= 0.0 && x.is_finite())
    {
        anyhow::bail!("--max-rmse must be a finite number ≥ 0, not {x}");
    }
    if !(args.tolerance >= 0.0 && args.tolerance.is_finite()) {
        anyhow::bail!(
            "--tolerance must be a finite number ≥ 0, not {}",
            args.tolerance
        );
    }
    if let Some(s) = args.heat_scale
        && !(s > 0.0 && s.is_finite())
    {
        anyhow::bail!("--heat-scale must be a finite number > 0, not {s}");
    }
    let sides = args
        .sides
        .iter()
        .map(|s| s.parse::<Side>())
        .collect::<std::result::Result<Vec<_>, _>>()?;
    if sides.len() < 2 {
        anyhow::bail!(
            "compare needs at least two --side values (got {}), e.g. --side vulkan --side cpu:f32",
            sides.len()
        );
    }
    let (scene, name) = args.scene.load()?;
    let settings = CompareSettings {
        width: args.size.0,
        height: args.size.1,
        precision: args.precision,
        kernel: args.kernel.kernel,
        workgroup: [args.workgroup.0, args.workgroup.1],
        tile: [args.tile.0, args.tile.1],
        validation: args.validation.on(),
        executable: None,
    };
    let thresholds = Thresholds {
        max_rmse: args.max_rmse,
        max_interior_pixels: args.max_interior_pixels,
    };
    let (mut report, renders) = compare::compare(
        &name,
        &scene,
        &sides,
        &settings,
        args.tolerance,
        thresholds,
        &mut |i, side| {
            eprintln!(
                "rendering side {i} '{}' ({}){}",
                side.label,
                side.spec,
                if side.in_child() {
                    " in a child process"
                } else {
                    ""
                }
            )
        },
    )?;
    compare::write_outputs(
        &mut report,
        &renders,
        scene.exposure as f32,
        &args.out,
        args.heat_scale,
    )
    .with_context(|| format!("writing the comparison into {}", args.out.display()))?;
    print!("{}", compare::table(&report));
    println!(
        "wrote {} heat map{}, {} and {}",
        report.pairs.len(),
        if report.pairs.len() == 1 { "" } else { "s" },
        report
            .contact_sheet
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_else(|| format!("no contact sheet ({})", plot::NOT_DRAWN)),
        report
            .json
            .as_ref()
            .map(|p| p.display().to_string())
            .unwrap_or_default()
    );
    let unclean = report.unclean_sides();
    Ok(if !unclean.is_empty() {
        Verdict::Unclean(unclean)
    } else if report.pass {
        Verdict::Pass
    } else {
        Verdict::Fail
    })
}
