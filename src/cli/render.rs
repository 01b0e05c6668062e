//! `sdfmarch render`: one scene on a Vulkan device or the CPU reference, to a PNG or EXR image
//! and AOV heat maps.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::args::{
    DeviceArg, KernelArg, SceneArg, ValidationArg, gpu_options, parse_size, parse_tile,
    parse_workgroup,
};
use sdfmarch::Precision;
use sdfmarch::frame::Frame;
use sdfmarch::frame::output::{self, Aov};
use sdfmarch::render::{
    Backend, KernelSource, VulkanRenderer, VulkanSettings, check_frame_fits, render_cpu_with,
    tuning, workgroup_note,
};

/// Vulkan device and dispatch flags.
#[derive(clap::Args, Clone)]
pub struct GpuArgs {
    #[command(flatten)]
    device: DeviceArg,
    /// Tile size WxH dispatched at a time (clamped to the image) [default: 256x256, or the
    /// tuning cache's entry when neither --tile nor --workgroup is given]
    #[arg(long, value_parser = parse_tile)]
    tile: Option<(u32, u32)>,
    /// Workgroup size XxY [default: 8x8, or the tuning cache's entry]
    #[arg(long, value_parser = parse_workgroup)]
    workgroup: Option<(u32, u32)>,
    #[command(flatten)]
    validation: ValidationArg,
    #[command(flatten)]
    kernel: KernelArg,
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Compile from scratch: do not read or write the kernel cache (SPIR-V and the Vulkan
    /// pipeline cache in $SDFMARCH_CACHE_DIR/kernels, else $XDG_CACHE_HOME/sdfmarch/kernels,
    /// else ~/.cache/sdfmarch/kernels).
    #[arg(long)]
    no_cache: bool,
    #[command(flatten)]
    scene: SceneArg,
    /// Rendering backend.
    #[arg(long, value_enum, default_value = "vulkan")]
    backend: Backend,
    /// Image size, WxH.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    size: (u32, u32),
    /// Floating-point precision.
    #[arg(long, default_value = "f32")]
    precision: Precision,
    /// Output file (.png tone-mapped, .exr linear float).
    #[arg(short, long, default_value = "seed.png")]
    output: PathBuf,
    /// AOV heat maps to write beside the output: depth, steps, material, outcome.
    #[arg(long, value_delimiter = ',')]
    aov: Vec<Aov>,
    #[command(flatten)]
    gpu: GpuArgs,
}

/// A progress bar that stays hidden for renders that finish within a moment.
struct Progress {
    bar: ProgressBar,
    start: Instant,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    fn new(total: u64, unit: &str) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            start: Instant::now(),
            shown: false.into(),
        }
    }
    fn set(&self, pos: u64) {
        use std::sync::atomic::Ordering;
        if !self.shown.load(Ordering::Relaxed) && self.start.elapsed().as_millis() > 400 {
            self.shown.store(true, Ordering::Relaxed);
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.set_position(pos.max(self.bar.position()));
    }
    fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// Runs `sdfmarch render`.
pub fn run(args: RenderArgs) -> Result<()> {
    let (scene, name) = args.scene.load()?;
    let (w, h) = args.size;
    // Refuse what cannot succeed before any work: a frame that does not fit in memory, an output
    // that cannot be written.
    check_frame_fits(w, h, None)?;
    output::check_writable(&args.output)?;
    let start = Instant::now();
    let mut extra = String::new();
    let mut not_computed = None;
    let frame: Frame = match args.backend {
        Backend::Cpu => {
            let progress = Progress::new(u64::from(h), "rows");
            let f = render_cpu_with(
                &scene,
                w,
                h,
                args.precision,
                args.gpu.kernel.kernel,
                &|rows| progress.set(u64::from(rows)),
            )
            .frame;
            progress.finish();
            f
        }
        Backend::Vulkan => {
            let options = gpu_options(&args.gpu.device, args.gpu.validation);
            let cache = (!args.no_cache)
                .then(tuning::cache_dir)
                .and_then(|d| d.ok())
                .map(|d| d.join("kernels"));
            let renderer = match cache {
                Some(dir) => VulkanRenderer::with_cache_dir(&options, dir),
                None => VulkanRenderer::new(&options),
            }
            .context("opening the Vulkan device")?;
            let info = renderer.context().info().clone();
            let mut settings = vulkan_settings(&args.gpu, args.precision);
            if args.gpu.tile.is_none() && args.gpu.workgroup.is_none() {
                super::profile::apply_tuning(&info, &scene, w, h, &mut settings);
            }
            let note = workgroup_note(&info.device_type, info.subgroup_size, settings.workgroup);
            if let Some(note) = note {
                eprintln!("note: {note}");
            }
            let progress = Progress::new(1, "tiles");
            let r = renderer
                .render(&scene, w, h, &settings, &mut |done, total| {
                    progress.bar.set_length(total as u64);
                    progress.set(done as u64)
                })
                .with_context(|| format!("rendering {name} on {}", info.name))?;
            progress.finish();
            args.gpu.validation.report(&renderer);
            if let Some(w) = renderer.cache_warning() {
                eprintln!("warning: {w}");
            }
            println!(
                "compile (scene to pipeline ready): {:.3} s ({}, {:.3} s; pipeline {:.1} ms)",
                (r.compile + r.pipeline).as_secs_f64(),
                match r.kernel_source {
                    Some(KernelSource::Disk) => "SPIR-V from the kernel cache",
                    Some(KernelSource::Memory) => "SPIR-V from memory",
                    _ => "generated and compiled",
                },
                r.compile.as_secs_f64(),
                r.pipeline.as_secs_f64() * 1e3,
            );
            extra = format!(
                " on {} ({} {}){}",
                info.name,
                info.driver_name,
                info.driver_info,
                r.timing
                    .as_ref()
                    .and_then(|t| t.gpu_sum_ns.map(|g| (g, t.tiles)))
                    .map(|(g, tiles)| format!(", GPU {:.3} s over {tiles} tiles", g * 1e-9))
                    .unwrap_or_default()
            );
            not_computed = renderer.loop_limit_error(&r.frame);
            r.frame
        }
    };
    let elapsed = start.elapsed().as_secs_f64();
    output::write_image(&frame, scene.exposure as f32, &args.output)
        .with_context(|| format!("writing the render of {name}"))?;
    for aov in &args.aov {
        let path = output::aov_path(&args.output, *aov);
        output::write_aov(&frame, *aov, &path)?;
        eprintln!("wrote {} heat map to {}", aov.name(), path.display());
    }
    let rays = f64::from(w) * f64::from(h);
    let [hit, far, out, cut] = frame.outcome_counts();
    let cut = if cut > 0 {
        format!(", {cut} NOT COMPUTED (driver loop limit)")
    } else {
        String::new()
    };
    println!(
        "{w}x{h} {} {} in {:.3} s, {:.2} Mrays/s ({hit} hit, {far} missed, {out} out of steps{cut}){extra} -> {}",
        args.backend.name(),
        args.precision,
        elapsed,
        rays / elapsed / 1e6,
        args.output.display()
    );
    match not_computed {
        Some(e) => Err(e).with_context(|| format!("rendering {name}")),
        None => Ok(()),
    }
}

fn vulkan_settings(a: &GpuArgs, precision: Precision) -> VulkanSettings {
    VulkanSettings {
        precision,
        variant: a.kernel.kernel,
        workgroup: a
            .workgroup
            .map_or(VulkanSettings::default().workgroup, |(x, y)| [x, y]),
        tile: a
            .tile
            .map_or(VulkanSettings::default().tile, |(x, y)| [x, y]),
        ..VulkanSettings::default()
    }
}
