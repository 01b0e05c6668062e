//! `sdfmarch tradeoff`: sweeps the marcher's settings for a scene and reports each
//! configuration's GPU time against its error from the independent oracle (or a converged CPU
//! f64 reference), split into geometry and shading, boundary pixels and the rest.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Context as _, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::args::{
    DeviceArg, SceneArg, ValidationArg, check_prefix_outputs, gpu_options, parse_size,
    parse_workgroup,
};
use sdfmarch::Precision;
use sdfmarch::render::{Variant, VulkanRenderer};
use sdfmarch::report::common::plot;
use sdfmarch::report::tradeoff::{
    self, Metric, Options, Reference, ReferenceSettings, Stage, Sweep, SweepAxis,
};
use sdfmarch::scene::NormalMethod;

/// Flags of `sdfmarch tradeoff`.
#[derive(clap::Args)]
pub struct TradeoffArgs {
    #[command(flatten)]
    scene: SceneArg,
    /// Image size, WxH.
    #[arg(long, default_value = "320x240", value_parser = parse_size)]
    size: (u32, u32),
    /// Timed renders per configuration (the median is reported).
    #[arg(long, default_value_t = 5)]
    repeats: usize,
    /// Max-steps values to sweep.
    #[arg(long, value_delimiter = ',', value_name = "N,..")]
    steps: Option<Vec<u32>>,
    /// Relative hit-epsilon values to sweep.
    #[arg(long, value_delimiter = ',', value_name = "E,..")]
    epsilon: Option<Vec<f64>>,
    /// Over-relaxation factors ω in [1, 2) to sweep (Keinert et al., with its fallback).
    #[arg(long, value_delimiter = ',', value_name = "W,..")]
    relaxation: Option<Vec<f64>>,
    /// Lipschitz division values to sweep: on, off.
    #[arg(long, value_delimiter = ',', value_parser = parse_on_off, value_name = "on|off,..")]
    lipschitz: Option<Vec<bool>>,
    /// Normal methods to sweep: central, tetrahedron.
    #[arg(long, value_delimiter = ',', value_parser = parse_normals, value_name = "METHOD,..")]
    normals: Option<Vec<NormalMethod>>,
    /// AO sample counts to sweep (0 = AO off).
    #[arg(long, value_delimiter = ',', value_name = "N,..")]
    ao: Option<Vec<u32>>,
    /// Precisions to sweep: f32, f64.
    #[arg(long, value_delimiter = ',', value_name = "f32|f64,..")]
    precision: Option<Vec<Precision>>,
    /// Kernel variants to sweep: specialised, all-features.
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "VARIANT,..",
        hide_possible_values = true
    )]
    kernel: Option<Vec<Variant>>,
    /// Only sweep these axes (the others stay at the scene's settings): steps, epsilon,
    /// relaxation, lipschitz, normals, ao, precision, kernel.
    #[arg(long, value_delimiter = ',', value_name = "AXIS,..")]
    axes: Option<Vec<SweepAxis>>,
    /// Axes combined as a full product ("none" for none); the others vary one at a time.
    #[arg(long, value_delimiter = ',', default_value = "steps,epsilon", value_parser = parse_grid_axis, value_name = "AXIS,..")]
    grid: Vec<Option<SweepAxis>>,
    /// Wrong-pixel tolerance on the max abs linear RGB difference.
    #[arg(long, default_value_t = 0.01)]
    tolerance: f32,
    /// Error used for the Pareto front and the plot: rmse, max-abs, wrong, holes.
    #[arg(long, default_value = "rmse")]
    metric: Metric,
    /// What the errors are measured against: oracle (the independent oracle of the scene model,
    /// f64, surfaces from the field's sign) or converged (the CPU reference of the same plan in
    /// f64 with tight marching, --reference-steps and --reference-epsilon).
    #[arg(long, default_value = "oracle")]
    reference: Reference,
    /// Max steps of the converged reference.
    #[arg(long, default_value_t = ReferenceSettings::default().max_steps)]
    reference_steps: u32,
    /// Relative hit epsilon of the converged reference.
    #[arg(long, default_value_t = ReferenceSettings::default().hit_epsilon)]
    reference_epsilon: f64,
    /// Do not read or write the reference cache.
    #[arg(long)]
    no_cache: bool,
    /// Output prefix: writes PREFIX.csv, PREFIX.json, PREFIX.png and PREFIX.svg.
    #[arg(short, long, default_value = "tradeoff")]
    output: PathBuf,
    #[command(flatten)]
    device: DeviceArg,
    /// Workgroup size XxY.
    #[arg(long, default_value = "8x8", value_parser = parse_workgroup)]
    workgroup: (u32, u32),
    #[command(flatten)]
    validation: ValidationArg,
}

fn parse_on_off(s: &str) -> std::result::Result<bool, String> {
    match s {
        "on" | "true" => Ok(true),
        "off" | "false" => Ok(false),
        o => Err(format!("'{o}': expected on or off")),
    }
}

fn parse_normals(s: &str) -> std::result::Result<NormalMethod, String> {
    match s {
        "central" => Ok(NormalMethod::Central),
        "tetrahedron" => Ok(NormalMethod::Tetrahedron),
        o => Err(format!("'{o}': expected central or tetrahedron")),
    }
}

fn parse_grid_axis(s: &str) -> std::result::Result<Option<SweepAxis>, String> {
    if s == "none" {
        Ok(None)
    } else {
        s.parse().map(Some)
    }
}

impl TradeoffArgs {
    /// The sweep the flags ask for: the default values of each axis unless given.
    fn sweep(&self) -> Sweep {
        let d = Sweep::default();
        let keep = |a: SweepAxis| self.axes.as_ref().is_none_or(|x| x.contains(&a));
        fn pick<T: Clone>(on: bool, given: &Option<Vec<T>>, default: Vec<T>) -> Vec<T> {
            if on {
                given.clone().unwrap_or(default)
            } else {
                Vec::new()
            }
        }
        Sweep {
            max_steps: pick(keep(SweepAxis::Steps), &self.steps, d.max_steps),
            hit_epsilon: pick(keep(SweepAxis::Epsilon), &self.epsilon, d.hit_epsilon),
            relaxation: pick(keep(SweepAxis::Relaxation), &self.relaxation, d.relaxation),
            lipschitz: pick(keep(SweepAxis::Lipschitz), &self.lipschitz, d.lipschitz),
            normals: pick(keep(SweepAxis::Normals), &self.normals, d.normals),
            ao_samples: pick(keep(SweepAxis::Ao), &self.ao, d.ao_samples),
            precision: pick(keep(SweepAxis::Precision), &self.precision, d.precision),
            variant: pick(keep(SweepAxis::Kernel), &self.kernel, d.variant),
            grid: self.grid.iter().flatten().copied().collect(),
        }
    }
}

/// Runs `sdfmarch tradeoff`.
pub fn run(args: TradeoffArgs) -> Result<()> {
    check_prefix_outputs(&args.output, &["csv", "json", "png", "svg"])?;
    let sweep = args.sweep();
    // The reference is f64; the sweep renders in its precisions.
    let mut precisions = sweep.precision.clone();
    precisions.push(Precision::F64);
    let (scene, name) = args.scene.load_for(&precisions)?;
    let mut options = Options {
        width: args.size.0,
        height: args.size.1,
        repeats: args.repeats,
        tolerance: args.tolerance,
        metric: args.metric,
        against: args.reference,
        reference: ReferenceSettings {
            max_steps: args.reference_steps,
            hit_epsilon: args.reference_epsilon,
            ..ReferenceSettings::default()
        },
        cache_dir: if args.no_cache {
            None
        } else {
            tradeoff::cache_dir()
        },
        ..Options::default()
    };
    options.dispatch.workgroup = [args.workgroup.0, args.workgroup.1];
    // Fail on bad values before opening a device or rendering the reference.
    sweep.validate()?;
    options.validate()?;
    let renderer = VulkanRenderer::new(&gpu_options(&args.device, args.validation))
        .context("opening the Vulkan device")?;

    let bar = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
    bar.set_style(
        ProgressStyle::with_template("{elapsed_precise} {msg} [{bar:40}] {pos}/{len}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let progress = |s: Stage| {
        let (msg, done, total) = match s {
            Stage::Reference(d, t) => ("reference rows", d, t),
            Stage::Compile(d, t) => ("compiling and diffing configurations", d, t),
            Stage::Timing(d, t) => ("timed renders", d, t),
        };
        bar.set_message(msg);
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let result =
        tradeoff::run(&renderer, &scene, &name, &sweep, &options, &progress).with_context(|| {
            format!(
                "tradeoff study of {name} on {}",
                renderer.context().info().name
            )
        });
    bar.finish_and_clear();
    let study = match result {
        Ok(s) => s,
        Err(e) => {
            args.validation.report(&renderer);
            return Err(e);
        }
    };
    // The files are written even when stdout is closed early (`| head`).
    let mut out = std::io::stdout().lock();
    let printed = out.write_all(study.table().as_bytes());
    let written = study
        .write_all(&args.output)
        .with_context(|| format!("writing the tradeoff report {}", args.output.display()))?;
    let mut names: Vec<String> = written.iter().map(|p| p.display().to_string()).collect();
    if !plot::ENABLED {
        names.push(format!("no plot ({})", plot::NOT_DRAWN));
    }
    let printed = printed
        .and_then(|()| writeln!(out, "wrote {}", names.join(", ")))
        .and_then(|()| out.flush());
    drop(out);
    // Exits with status 3 on validation warnings or errors.
    args.validation.report(&renderer);
    printed.map_err(super::print::stdout_error)
}
