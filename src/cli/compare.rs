//! `sdfmarch compare`: one scene on several Vulkan devices/drivers, the CPU reference and saved
//! frames, every pair (or every side against a referee, or chosen pairs) diffed; a table, heat
//! maps, a contact sheet and a JSON report; `--explain` attributes differences to builtins;
//! thresholds give the exit status (0 pass, 1 fail, 2 error, 3 validation).

use super::print::say;
use std::path::PathBuf;

use anyhow::{Context as _, Result};

use super::args::{KernelArg, SceneArg, ValidationArg, parse_size, parse_tile, parse_workgroup};
use super::exit::{self, Exit};
use sdfmarch::Precision;
use sdfmarch::frame::codec::read_frame_file_with_meta;
use sdfmarch::frame::output;
use sdfmarch::render::SoftBuiltins;
use sdfmarch::report::common::plot;
use sdfmarch::report::compare::{
    self, CompareSettings, DEFAULT_TOLERANCE, PairChoice, Side, Target, Thresholds, set_flips,
    set_interior, set_rmse,
};

const AFTER_HELP: &str = "\
SIDES ([LABEL=]SPEC):
  cpu, cpu:f32, cpu:f64        the CPU reference (cpu: in --precision)
  vulkan                       the default Vulkan device
  vulkan:DEVICE                a Vulkan device by index or (part of) its name
  icd:MANIFEST.json[:DEVICE]   a Vulkan driver by its ICD manifest, rendered in a child process
                               with VK_DRIVER_FILES and VK_ICD_FILENAMES set to it
  env:K=V[,K=V...]:SPEC        SPEC in a child process with extra environment
                               (values cannot contain ':' or ',')
  file:FRAME                   a frame saved by `sdfmarch render --frame FRAME` (on this or
                               another machine); refused when its scene, size or settings differ
  oracle                       the independent f64 oracle (src/oracle): first surfaces from the
                               field's sign, on the CPU; slow, use small sizes. A pair with it
                               is judged by it: wrong pixels (geometry, material) count as
                               flips, colour beyond the tolerance as interior differences, and
                               the pixels it cannot judge (near misses, material edges, rays out
                               of steps) are excused and listed, not counted
  LABEL= names the side (no ':' or '=' in it), e.g. lvp128=env:LP_NATIVE_VECTOR_WIDTH=128:vulkan

Every side renders the same scene, size and settings. Every pair (A before B) is diffed, or
every side against --reference, or the --pairs given. Thresholds apply to every compared pair
(--max-rmse 1e-3) or to one (--max-rmse 1-3=2e-3); without any, nothing is checked and the
command says so.

OUTPUT (in --out): diff-A-B.png per pair, contact-sheet.png, compare.json.

EXIT STATUS: 0 every compared pair within its thresholds (or none given); 1 a pair exceeds
one, or a side did not compute some pixels; 2 any other error (bad arguments, a side that fails
to render, a saved frame that does not fit, an unwritable output); 3 with validation on
(--validation or SDFMARCH_VALIDATION=1), the layer reported warnings or errors on a side, or a
side leaked Vulkan objects (the report is written first).";

/// Flags of `sdfmarch compare`.
#[derive(clap::Args)]
#[command(after_help = AFTER_HELP)]
pub struct CompareArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// A side to render and compare (give two or more); see SIDES below.
    #[arg(long = "side", value_name = "SIDE")]
    sides: Vec<String>,
    /// The referee: compare every other side against it only and rank them by their distance
    /// to it. A side's number or label, or a side spec (added as the last side), e.g. cpu:f64.
    #[arg(long, value_name = "SIDE", conflicts_with = "pairs")]
    reference: Option<String>,
    /// The pairs to compare, A-B by side number, e.g. 1-2,1-3 (default: every pair).
    #[arg(long, value_name = "A-B,..")]
    pairs: Option<String>,
    /// Image size, WxH (the same on every side) [default: a saved frame's size, else 320x240].
    #[arg(long, value_parser = parse_size)]
    size: Option<(u32, u32)>,
    /// Precision of the Vulkan sides and of `cpu` sides that name none [default: a saved Vulkan
    /// frame's, else f32].
    #[arg(long)]
    precision: Option<Precision>,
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
    /// Fail (exit 1) when a pair's RMSE over linear RGB exceeds X; A-B=X for one pair
    /// (repeatable).
    #[arg(long, value_name = "[A-B=]X")]
    max_rmse: Vec<String>,
    /// Fail (exit 1) when a pair has more interior pixels beyond the tolerance than N; A-B=N
    /// for one pair (repeatable).
    #[arg(long, value_name = "[A-B=]N")]
    max_interior_pixels: Vec<String>,
    /// Fail (exit 1) when more than N pixels of a pair flip (hit/miss or material); A-B=N for
    /// one pair (repeatable).
    #[arg(long, value_name = "[A-B=]N")]
    max_flips: Vec<String>,
    /// Explain the differences: render the differing pairs again with the kernel's software
    /// sin/cos and pow and report how much of each pair's difference vanishes.
    #[arg(long)]
    explain: bool,
    /// Folder for the heat maps, the contact sheet and compare.json.
    #[arg(short, long, default_value = "compare-out")]
    out: PathBuf,
    /// Difference at the top of the heat maps' ramp (default: each pair's 99th percentile of
    /// its differing interior pixels; the maximum is stated beside it).
    #[arg(long, value_name = "X")]
    heat_scale: Option<f32>,
    /// Internal: render one side of a parent `compare` (a job file it wrote).
    #[arg(long, hide = true, value_name = "FILE")]
    child_job: Option<PathBuf>,
}

/// Runs `sdfmarch compare`: 0 pass, 1 a threshold fails, 2 error, 3 validation problems
/// (`cli/exit.rs`).
pub fn run(args: CompareArgs) -> Result<()> {
    match &args.child_job {
        Some(job) => Ok(compare::run_child_job(job)?),
        None => run_compare(&args),
    }
}

/// The thresholds of the flags.
fn thresholds(args: &CompareArgs) -> Result<Thresholds> {
    let mut t = Thresholds::default();
    for v in &args.max_rmse {
        t.add("--max-rmse", v, &set_rmse)?;
    }
    for v in &args.max_interior_pixels {
        t.add("--max-interior-pixels", v, &set_interior)?;
    }
    for v in &args.max_flips {
        t.add("--max-flips", v, &set_flips)?;
    }
    Ok(t)
}

/// The sides of the flags, labels made unique, and the pairs to compare (`--reference` may add
/// a side).
fn sides_and_pairs(args: &CompareArgs) -> Result<(Vec<Side>, PairChoice)> {
    let mut sides = args
        .sides
        .iter()
        .map(|s| s.parse::<Side>())
        .collect::<std::result::Result<Vec<_>, _>>()?;
    let choice = match (&args.reference, &args.pairs) {
        (Some(r), _) => {
            let r = r.trim();
            let found = r
                .parse::<usize>()
                .ok()
                .filter(|i| (1..=sides.len()).contains(i))
                .or_else(|| {
                    sides
                        .iter()
                        .position(|s| s.label == r || s.spec == r)
                        .map(|i| i + 1)
                });
            match found {
                Some(i) => PairChoice::Reference(i),
                None => {
                    let side: Side = r.parse().with_context(|| {
                        format!(
                            "--reference '{r}': not a side number, a \
                                                  label or a side"
                        )
                    })?;
                    sides.push(side);
                    PairChoice::Reference(sides.len())
                }
            }
        }
        (None, Some(p)) => compare::parse_pairs(p)?,
        (None, None) => PairChoice::All,
    };
    if sides.len() < 2 {
        anyhow::bail!(
            "compare needs at least two --side values (got {}), e.g. --side vulkan --side cpu:f32",
            sides.len()
        );
    }
    compare::unique_labels(&mut sides)?;
    Ok((sides, choice))
}

/// The size and precision: as given, else those of the first saved frame, else the defaults.
fn size_and_precision(args: &CompareArgs, sides: &[Side]) -> Result<((u32, u32), Precision)> {
    let mut size = args.size;
    let mut precision = args.precision;
    for side in sides {
        if let Target::File { path } = &side.target
            && (size.is_none() || precision.is_none())
        {
            let (frame, meta) =
                read_frame_file_with_meta(path).with_context(|| format!("--side {}", side.spec))?;
            size.get_or_insert((frame.width, frame.height));
            if let Some(m) = meta.filter(|m| m.backend == "vulkan")
                && precision.is_none()
            {
                precision = m.precision.parse().ok();
            }
        }
    }
    Ok((
        size.unwrap_or((320, 240)),
        precision.unwrap_or(Precision::F32),
    ))
}

/// Renders, compares, explains, writes and prints; the verdict is the error (exit 1 or 3).
fn run_compare(args: &CompareArgs) -> Result<()> {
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
    let thresholds = thresholds(args)?;
    let (sides, choice) = sides_and_pairs(args)?;
    let (size, precision) = size_and_precision(args, &sides)?;
    // The scene is checked in every precision a side renders it in.
    let precisions: Vec<Precision> = sides
        .iter()
        .map(|s| match s.target {
            Target::Cpu { precision: Some(p) } => p,
            _ => precision,
        })
        .collect();
    let (scene, name) = args.scene.load_for(&precisions)?;
    // Every output is checked before any side renders.
    if args.out.as_os_str() == "-" {
        anyhow::bail!(
            "--out -: compare writes a folder (heat maps, the contact sheet, compare.json), not \
             the standard output: give a folder, e.g. -o compare-out"
        );
    }
    output::check_folder_writable(&args.out)
        .with_context(|| format!("--out {}", args.out.display()))?;
    if args.out.is_dir() {
        for file in ["contact-sheet.png", "compare.json"] {
            output::check_file_writable(&args.out.join(file))?;
        }
    }
    let settings = CompareSettings {
        width: size.0,
        height: size.1,
        precision,
        kernel: args.kernel.kernel,
        workgroup: [args.workgroup.0, args.workgroup.1],
        tile: [args.tile.0, args.tile.1],
        validation: args.validation.on(),
        soft_builtins: SoftBuiltins::NONE,
        executable: None,
    };
    let (mut report, mut renders) = compare::compare(
        &name,
        &scene,
        &sides,
        &settings,
        args.tolerance,
        thresholds,
        &choice,
        &mut |i, side| {
            say!(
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
    if args.explain {
        compare::explain(
            &mut report,
            &mut renders,
            &sides,
            &scene,
            &settings,
            &mut |what| say!("{what}"),
        )?;
    }
    compare::write_outputs(
        &mut report,
        &renders,
        scene.exposure as f32,
        &args.out,
        args.heat_scale,
    )
    .with_context(|| format!("writing the comparison into {}", args.out.display()))?;
    let mut printed = super::print::out_str(&compare::table(&report));
    printed = printed.and_then(|()| {
        super::print::out!(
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
        )
    });
    printed?;
    let unclean = report.unclean_sides();
    if !unclean.is_empty() {
        return Err(Exit::Validation(unclean.join("\n")).into());
    }
    if !report.pass {
        let failed = report.pairs.iter().filter(|p| !p.pass).count();
        return Err(exit::check_failed(format!(
            "{failed} of {} pairs fail (see the table)",
            report.pairs.len()
        )));
    }
    Ok(())
}
