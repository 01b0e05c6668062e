//! `sdfmarch render`: one scene on a Vulkan device or the CPU reference, to a PNG or EXR image
//! and AOV heat maps.

use super::print::say;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result};

use super::args::{
    PngArg, RenderDeviceArg, SceneArg, ValidationArg, gpu_options, parse_size, parse_tile,
    parse_workgroup,
};
use sdfmarch::Precision;
use sdfmarch::files;
use sdfmarch::frame::codec::write_frame_file_with_meta;
use sdfmarch::frame::encode::write_streamed;
use sdfmarch::frame::output::{self, Aov};
use sdfmarch::frame::part::{PartHeader, shard_rows, shard_tiles, write_part};
use sdfmarch::frame::stream::{Assembler, BandSink, Collect, Stats, Tee};
use sdfmarch::gpu::GpuOptions;
use sdfmarch::render::{
    Backend, KernelSource, RecordLayout, Variant, VulkanRenderer, VulkanSettings, check_frame_fits,
    render_cpu_bands, render_multi, tuning, workgroup_note,
};
use sdfmarch::report::common::schema::{self, Ready};
use sdfmarch::report::compare::render_meta;

use super::print::Lines;
use super::progress::Progress;
use super::render_report::{RenderReport, Summary};
use sdfmarch::scene::Scene;

/// Vulkan device and dispatch flags.
#[derive(clap::Args, Clone)]
pub struct GpuArgs {
    #[command(flatten)]
    device: RenderDeviceArg,
    /// Tile size WxH dispatched at a time (clamped to the image) [default: 256x256, or the
    /// tuning cache's entry when neither --tile nor --workgroup is given]
    #[arg(long, value_parser = parse_tile)]
    tile: Option<(u32, u32)>,
    /// Workgroup size XxY [default: 8x8, or the tuning cache's entry]
    #[arg(long, value_parser = parse_workgroup)]
    workgroup: Option<(u32, u32)>,
    #[command(flatten)]
    validation: ValidationArg,
    /// Kernel variant [default: specialised]
    #[arg(long, value_enum)]
    kernel: Option<Variant>,
}

impl GpuArgs {
    /// The Vulkan-only flags given on the command line, by name (refused with `--backend cpu`).
    pub(super) fn given(&self, no_cache: bool) -> Vec<&'static str> {
        [
            ("--device", self.device.device.is_some()),
            ("--allow-mixed", self.device.allow_mixed),
            ("--fence-timeout", self.device.fence_timeout.is_some()),
            ("--tile", self.tile.is_some()),
            ("--workgroup", self.workgroup.is_some()),
            ("--validation", self.validation.validation),
            // The CPU reference traces primary rays as --kernel specialised or naive does
            // (plan::march::Algorithm); the all-features variant is Vulkan's only.
            ("--kernel", self.kernel == Some(Variant::AllFeatures)),
            ("--no-cache", no_cache),
        ]
        .into_iter()
        .filter_map(|(name, given)| given.then_some(name))
        .collect()
    }
}

#[derive(clap::Args)]
pub struct RenderArgs {
    /// Compile from scratch: do not read or write the kernel cache (SPIR-V and the Vulkan
    /// pipeline cache in $SDFMARCH_CACHE_DIR/kernels, else $XDG_CACHE_HOME/sdfmarch/kernels,
    /// else ~/.cache/sdfmarch/kernels).
    #[arg(long)]
    pub(super) no_cache: bool,
    #[command(flatten)]
    scene: SceneArg,
    /// Rendering backend.
    #[arg(long, value_enum, default_value = "vulkan")]
    pub(super) backend: Backend,
    /// Image size, WxH.
    #[arg(long, default_value = "1024x768", value_parser = parse_size)]
    pub(super) size: (u32, u32),
    /// Floating-point precision.
    #[arg(long, default_value = "f32")]
    pub(super) precision: Precision,
    /// Output file (.png tone-mapped, .exr linear float; `-`: PNG to the standard output, the
    /// summary then on stderr) [default: the scene file's stem with .png in the current folder;
    /// seed.png for the built-in scene]
    #[arg(short, long)]
    pub(super) output: Option<PathBuf>,
    #[command(flatten)]
    pub(super) png: PngArg,
    /// Also write the summary as JSON (schema `sdfmarch-render`, docs/schema) to FILE, or to the
    /// standard output with `-` (the summary line then goes to stderr).
    #[arg(long, value_name = "FILE|-")]
    pub(super) json: Option<PathBuf>,
    /// AOV heat maps to write beside the output (OUT.depth.png, ...): depth, normal (RGB =
    /// 0.5 + 0.5 n), steps, material, outcome.
    #[arg(long, value_delimiter = ',')]
    pub(super) aov: Vec<Aov>,
    /// Also write the frame, lossless (linear float RGBA and every AOV), with what it is a
    /// render of (scene hash, size, settings, device, driver, host): a side for
    /// `sdfmarch compare --side file:FILE`, on this machine or another.
    #[arg(long, value_name = "FILE")]
    pub(super) frame: Option<PathBuf>,
    /// Render shard I of N only (1-based): a deterministic share of the tiles (a contiguous
    /// run of whole tile rows), written with what it is a render of to a partial frame file
    /// (-o, default `<stem>.shard-I-of-N.sdfpart`) for `sdfmarch merge` (docs/scale.md).
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub(super) shard: Option<(u32, u32)>,
    #[command(flatten)]
    pub(super) gpu: GpuArgs,
    #[command(flatten)]
    pub(super) budget: super::budget::BudgetArgs,
}

/// Parses `--shard I/N`: 1 ≤ I ≤ N.
fn parse_shard(s: &str) -> std::result::Result<(u32, u32), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("'{s}': expected I/N, e.g. 2/8"))?;
    let num = |v: &str| {
        v.trim().parse::<u32>().map_err(|e| match e.kind() {
            std::num::IntErrorKind::PosOverflow => {
                format!(
                    "'{s}': '{v}' is too large for a shard number (at most {})",
                    u32::MAX
                )
            }
            _ => format!("'{s}': '{v}' is not a shard number ({e})"),
        })
    };
    let (i, n) = (num(i)?, num(n)?);
    if n == 0 {
        return Err(format!("'{s}': the number of shards N must be at least 1"));
    }
    if i == 0 || i > n {
        return Err(format!(
            "'{s}': the shard I must be in 1..={n} (shards count from 1)"
        ));
    }
    Ok((i, n))
}

impl RenderArgs {
    /// `--output`, else `<scene stem>.png` (`seed.png` for the built-in scene).
    fn output_path(&self) -> PathBuf {
        self.output.clone().unwrap_or_else(|| {
            let stem = self
                .scene
                .scene
                .as_deref()
                .and_then(|p| p.file_stem())
                .filter(|s| !s.is_empty());
            let mut name = stem.map_or_else(|| "seed".into(), |s| s.to_os_string());
            match self.shard {
                Some((i, n)) => name.push(format!(".shard-{i}-of-{n}.sdfpart")),
                None => name.push(".png"),
            }
            PathBuf::from(name)
        })
    }
}

impl RenderArgs {
    /// What `render_check.rs` reads of the flags.
    fn planned(&self) -> super::render_check::Planned<'_> {
        super::render_check::Planned {
            backend: self.backend,
            max_error: self.budget.max_error.is_some(),
            vulkan_only: self.gpu.given(self.no_cache),
            shard: self.shard.is_some(),
            aov: &self.aov,
            frame: self.frame.as_deref(),
            json: self.json.as_deref(),
            png: &self.png,
        }
    }
}

/// Runs `sdfmarch render`.
pub fn run(args: RenderArgs) -> Result<()> {
    // Refuse what cannot succeed before any work: flags of the other backend, a frame that
    // does not fit in memory, an output that cannot be written, values the precision loses.
    let out = args.output_path();
    super::render_check::check_args(&args.planned(), &out)?;
    let (scene, name) = args.scene.load_for(&[args.precision])?;
    let (w, h) = args.size;
    // Only heat maps (normalised to the whole frame) and --frame keep the frame: the image
    // itself streams, rows in flight only.
    let keep_frame = !args.aov.is_empty() || args.frame.is_some();
    if keep_frame {
        check_frame_fits(w, h, None).context("--aov and --frame keep the whole frame")?;
    }
    // The standard output carries the image, the JSON or the frame: the summary goes to stderr.
    let to_stdout = [Some(&out), args.json.as_ref(), args.frame.as_ref()]
        .into_iter()
        .flatten()
        .any(|p| super::print::is_stdout(p));
    let summary = Lines::new(to_stdout);
    let start = Instant::now();
    let job = match args.backend {
        Backend::Cpu => None,
        Backend::Vulkan => Some(prepare_vulkan(&args, &scene, &summary)?),
    };
    let scene = job
        .as_ref()
        .and_then(|j| j.chosen.as_ref())
        .unwrap_or(&scene);
    let meta = render_meta(
        &name,
        scene,
        args.precision,
        job.as_ref().map(|j| (&j.info, &j.settings)),
    );
    let meta = match &job {
        Some(j) => super::multidevice::mosaic_meta(&j.renderers(), meta),
        None => meta,
    };
    let tile = job
        .as_ref()
        .map_or(CPU_SHARD_TILE, |j| j.settings.tile)
        .map(|t| t.max(1));
    let rows = rows_of(args.shard, h, tile)?;
    let mut stats = Stats::default();
    let mut collect = keep_frame.then(|| Collect::new(w, h));
    let mut produce = |sink: &mut dyn BandSink| -> Result<Summary> {
        let mut sinks: Vec<&mut dyn BandSink> = vec![sink, &mut stats];
        if let Some(c) = collect.as_mut() {
            sinks.push(c);
        }
        let mut tee = Tee(sinks);
        match &job {
            None => render_cpu_job(&args, scene, rows.clone(), &mut tee),
            Some(j) => render_vulkan_job(&args, j, scene, rows.clone(), &mut tee, &summary),
        }
    };
    let mut r = match args.shard {
        None => write_streamed(
            &out,
            (w, h),
            (scene.exposure as f32, args.png.value()),
            &mut produce,
        ),
        Some((i, n)) => {
            let header = PartHeader {
                shard: i,
                shards: n,
                width: w,
                height: h,
                rows: [rows.start, rows.end],
                tile,
                tiles: shard_tiles(w, rows.clone(), tile),
                exposure: scene.exposure as f32,
                meta: meta.clone(),
            };
            write_part(&out, &header, &mut produce)
        }
    }
    .with_context(|| format!("rendering {name} to {}", out.display()))?;
    r.stats = stats;
    r.meta = meta;
    if let Some(j) = &job {
        r.not_computed = j
            .limited_renderer(&r)
            .loop_limit_error_of(r.stats.loop_limited(), r.stats.pixels);
        r.studied_s = j.studied_s;
    }
    // The summary's time is the render's, not the budget study's (`--max-error`).
    let wall_s = start.elapsed().as_secs_f64() - r.studied_s;
    if let Some(frame) = collect.map(Collect::into_frame) {
        write_full_frame_outputs(&args, &out, &frame, &r, &name)?;
    }
    let report = RenderReport::new(
        (args.size, args.backend, args.precision),
        &name,
        &out,
        &r,
        wall_s,
    );
    summary.line(&report.line());
    if let Some(path) = &args.json {
        let json = schema::to_json(schema::names::RENDER, &report)?;
        files::write_bytes(path, format!("{json}\n").as_bytes())
            .with_context(|| format!("writing --json {}", path.display()))?;
    }
    summary.finish()?;
    match r.not_computed {
        Some(e) => Err(e).with_context(|| format!("rendering {name}")),
        None => Ok(()),
    }
}

/// The rows a render covers: all of them, or shard I/N's ([`shard_rows`]).
fn rows_of(shard: Option<(u32, u32)>, h: u32, tile: [u32; 2]) -> Result<std::ops::Range<u32>> {
    let Some((i, n)) = shard else {
        return Ok(0..h);
    };
    let th = tile[1].min(h);
    shard_rows(h, th, i, n).with_context(|| {
        format!(
            "--shard {i}/{n}: the {h} rows make {} tile rows of {th} (the tile height): give at \
             most that many shards, or a smaller --tile",
            h.div_ceil(th)
        )
    })
}

/// What needs the whole frame: the AOV heat maps (normalised to it) and `--frame`.
fn write_full_frame_outputs(
    args: &RenderArgs,
    out: &std::path::Path,
    frame: &sdfmarch::frame::Frame,
    r: &Summary,
    name: &str,
) -> Result<()> {
    for aov in &args.aov {
        let path = output::aov_path(out, *aov);
        output::write_png(
            &sdfmarch::report::common::legend::aov_heat_map(frame, *aov),
            &path,
        )?;
        say!("wrote {} heat map to {}", aov.name(), path.display());
    }
    if let Some(path) = &args.frame {
        write_frame_file_with_meta(frame, Some(&r.meta), path)
            .with_context(|| format!("writing the frame of {name}"))?;
        say!("wrote the frame to {}", path.display());
    }
    Ok(())
}

/// Rows of the CPU reference into `sink`, in bands of about [`CPU_BAND_PIXELS`] pixels.
fn render_cpu_job(
    args: &RenderArgs,
    scene: &Scene,
    rows: std::ops::Range<u32>,
    sink: &mut dyn BandSink,
) -> Result<Summary> {
    let (w, h) = args.size;
    let progress = Progress::new(u64::from(rows.end - rows.start), "rows");
    let band_rows = (CPU_BAND_PIXELS / u64::from(w)).clamp(1, u64::from(h)) as u32;
    let variant = args.gpu.kernel.unwrap_or(Variant::Specialised);
    let took = render_cpu_bands(
        scene,
        (w, h),
        (args.precision, variant),
        rows,
        band_rows,
        &mut |y, band| {
            sink.band(y, band)
                .map_err(|e| anyhow::Error::new(e).context("writing the rendered rows"))
        },
        &|done| progress.set(u64::from(done)),
    );
    progress.finish();
    let took = took?;
    Ok(Summary::cpu(took.as_secs_f64()))
}

/// The tile grid of a CPU render's shards (`--shard`): tile rows of 64.
const CPU_SHARD_TILE: [u32; 2] = [256, 64];

/// Pixels the CPU reference renders at once (one band of rows; rows in parallel within it).
const CPU_BAND_PIXELS: u64 = 1 << 18;

/// The Vulkan device, settings and scene of a render, ready before its output opens.
struct VulkanJob {
    renderer: VulkanRenderer,
    /// The other devices of a multi-device render (`--device all`, `--device 0,2`), after
    /// `renderer`: empty for one device.
    others: Vec<VulkanRenderer>,
    /// Whether `--device` named several devices (even when only one was found).
    multi: bool,
    info: sdfmarch::render::DeviceInfo,
    settings: VulkanSettings,
    /// The scene with the marcher settings `--max-error` chose.
    chosen: Option<Scene>,
    /// Seconds of the error-budget study.
    studied_s: f64,
    /// How long the device, once open, waited for the kernel read or compiled on the other
    /// thread ([`open_reading_ahead`]); `None` where the render gets its kernel itself (several
    /// devices, nothing read ahead, `--max-error`).
    kernel_wait: Option<Duration>,
}

impl VulkanJob {
    /// The renderer of the device whose pixels hit the loop limit (the first device when none
    /// or one device did).
    fn limited_renderer(&self, r: &Summary) -> &VulkanRenderer {
        let pos = r
            .shares
            .as_ref()
            .and_then(|s| s.iter().position(|s| s.loop_limited > 0));
        match pos {
            Some(p) if p > 0 => &self.others[p - 1],
            _ => &self.renderer,
        }
    }

    /// Every renderer of the job, the first device first.
    fn renderers(&self) -> Vec<&VulkanRenderer> {
        std::iter::once(&self.renderer)
            .chain(&self.others)
            .collect()
    }
}

/// The record the kernel writes: only colour, steps and outcome
/// ([`RecordLayout::Colour`], a third of the bytes) when every output is a PNG of the image and
/// its statistics; the whole record for an EXR (which holds depth, normal and material), heat
/// maps, `--frame` and `--shard`'s partial frame file.
fn record_for(args: &RenderArgs) -> RecordLayout {
    let png = output::image_format(&args.output_path()).is_ok_and(|f| f == image::ImageFormat::Png);
    if png && args.aov.is_empty() && args.frame.is_none() && args.shard.is_none() {
        RecordLayout::Colour
    } else {
        RecordLayout::Full
    }
}

/// Opens the device, runs the error-budget study (`--max-error`) and applies the tuning cache.
fn prepare_vulkan(args: &RenderArgs, scene: &Scene, summary: &Lines) -> Result<VulkanJob> {
    let (w, h) = args.size;
    let devices = super::multidevice::choose(&args.gpu.device)?;
    let options = gpu_options(&args.gpu.device.single(), args.gpu.validation);
    let cache = (!args.no_cache)
        .then(tuning::cache_dir)
        .and_then(|d| match d {
            Ok(d) => Some(d.join("kernels")),
            Err(e) => {
                say!("warning: {e}: rendering without a kernel cache");
                None
            }
        });
    let limit = super::multidevice::cache_limit(cache.as_deref())?;
    let multi = devices.is_some();
    let mut kernel_wait = None;
    let (renderer, others) = match devices {
        Some(list) => {
            let mut all = super::multidevice::open(&list, &options, (cache.as_deref(), limit))?;
            let first = all.remove(0);
            (first, all)
        }
        None => {
            let (renderer, waited) = open_reading_ahead(args, scene, &options, (cache, limit))?;
            kernel_wait = waited;
            (renderer, Vec::new())
        }
    };
    let info = renderer.context().info().clone();
    let mut settings = vulkan_settings(args);
    let study_start = Instant::now();
    let user = super::budget::UserDispatch {
        workgroup: args.gpu.workgroup.map(|(x, y)| [x, y]),
        tile: args.gpu.tile.map(|(x, y)| [x, y]),
    };
    let chosen = super::budget::apply(
        &args.budget,
        &renderer,
        scene,
        (w, h),
        user,
        &mut settings,
        summary,
    )?;
    let studied_s = study_start.elapsed().as_secs_f64();
    if args.gpu.tile.is_none() && args.gpu.workgroup.is_none() && chosen.is_none() {
        super::profile::apply_tuning(&info, chosen.as_ref().unwrap_or(scene), w, h, &mut settings);
    }
    // A workgroup the device refuses fails at its dispatch, naming the limit: no note first.
    let [gx, gy] = settings.workgroup;
    let fits = gx <= info.max_compute_work_group_size[0]
        && gy <= info.max_compute_work_group_size[1]
        && gx.saturating_mul(gy) <= info.max_compute_work_group_invocations;
    let note = workgroup_note(&info.device_type, info.subgroup_size, settings.workgroup);
    if let Some(note) = note.filter(|_| fits) {
        say!("note: {note}");
    }
    Ok(VulkanJob {
        renderer,
        others,
        multi,
        info,
        settings,
        chosen,
        studied_s,
        kernel_wait,
    })
}

/// Opens the device, with the kernel cache folder `cache` when there is one; meanwhile another
/// thread reads the scene's kernel from it, or where it has none compiles it
/// ([`VulkanRenderer::compile_ahead`]: neither needs the device). With `--max-error` the scene
/// rendered is the study's choice, not known yet: the kernel is only read ahead. Returns the
/// renderer and, when the thread holds the kernel the render will take, how long the open
/// device waited for it.
fn open_reading_ahead(
    args: &RenderArgs,
    scene: &Scene,
    options: &GpuOptions,
    (cache, limit): (Option<PathBuf>, u64),
) -> Result<(VulkanRenderer, Option<Duration>)> {
    let settings = vulkan_settings(args);
    let studied = args.budget.max_error.is_some();
    if studied && cache.is_none() {
        let renderer = VulkanRenderer::new(options).context("opening the Vulkan device")?;
        return Ok((renderer, None));
    }
    std::thread::scope(|s| {
        // glslang recurses over a large kernel's code: the 2 MiB of a thread's default stack
        // overflowed on 500 rotated boxes (reserved, not used, as the scene reader's).
        let ahead = std::thread::Builder::new()
            .name("kernel".into())
            .stack_size(KERNEL_THREAD_STACK)
            .spawn_scoped(s, || match (&cache, studied) {
                (Some(dir), true) => VulkanRenderer::read_ahead(dir, scene, &settings),
                _ => VulkanRenderer::compile_ahead(cache.as_deref(), scene, &settings),
            })
            .context("starting the thread that prepares the kernel")?;
        let renderer = super::multidevice::open_renderer(options, (cache.as_deref(), limit))
            .context("opening the Vulkan device")?;
        let open = Instant::now();
        let mut waited = None;
        if let Ok(ahead) = ahead.join() {
            // With `--max-error` the render may draw another scene than the one read ahead.
            waited = (ahead.holds_kernel() && !studied).then(|| open.elapsed());
            renderer.adopt(ahead);
        }
        Ok((renderer, waited))
    })
}

/// The stack of the thread that compiles a kernel while the device opens (reserved, not used).
const KERNEL_THREAD_STACK: usize = 64 << 20;

/// Rows of the Vulkan render into `sink`: tiles as they are read back, assembled into rows.
fn render_vulkan_job(
    args: &RenderArgs,
    job: &VulkanJob,
    scene: &Scene,
    rows: std::ops::Range<u32>,
    sink: &mut dyn BandSink,
    summary: &Lines,
) -> Result<Summary> {
    if job.multi {
        return render_multi_job(args, job, scene, rows, sink, summary);
    }
    let (w, h) = args.size;
    let info = &job.info;
    let progress = Progress::new(1, "tiles");
    let preparing = Progress::spinner(format!(
        "preparing the kernel of {} primitives (plan, GLSL, SPIR-V, pipeline, driver)",
        scene.root.primitive_count()
    ));
    let mut assembler = Assembler::new(w, rows.clone(), sink);
    let rendered = job.renderer.render_stream(
        scene,
        (w, h),
        rows,
        &job.settings,
        &mut assembler,
        &mut |done, total| {
            preparing.finish_and_clear();
            progress.bar.set_length(total as u64);
            progress.set(done as u64)
        },
    );
    preparing.finish_and_clear();
    progress.finish();
    for warning in job.renderer.cache_warnings() {
        say!("warning: {warning}");
    }
    let r = rendered.with_context(|| format!("rendering on {}", info.name))?;
    assembler.finish()?;
    args.gpu.validation.report(&job.renderer);
    summary.line(&format!(
        "compile (scene to pipeline ready): {:.3} s ({}, {:.3} s; pipeline {:.3} s; driver \
         warm-up {:.3} s)",
        (r.compile + r.pipeline + r.warmup).as_secs_f64(),
        match r.kernel_source {
            KernelSource::Disk => "SPIR-V from the kernel cache",
            KernelSource::Memory => "SPIR-V from memory",
            _ => "generated and compiled",
        },
        r.compile.as_secs_f64(),
        r.pipeline.as_secs_f64(),
        r.warmup.as_secs_f64(),
    ));
    let startup = match r.kernel_source {
        KernelSource::Compiled => sdfmarch::render::compiler_startup().unwrap_or_default(),
        _ => Duration::ZERO,
    };
    Ok(Summary {
        compile_s: (r.compile + r.pipeline + r.warmup).as_secs_f64(),
        render_s: r.timing.wall.as_secs_f64(),
        kernel_source: Some(r.kernel_source),
        ready: Some(Ready {
            kernel_s: r.compile.as_secs_f64(),
            compiler_startup_s: startup.min(r.compile).as_secs_f64(),
            pipeline_s: r.pipeline.as_secs_f64(),
            warmup_s: r.warmup.as_secs_f64(),
            after_device_s: (job.kernel_wait.map_or(r.compile, |w| w.min(r.compile))
                + r.pipeline
                + r.warmup)
                .as_secs_f64(),
        }),
        gpu_s: r.timing.gpu_sum_ns.map(|g| g * 1e-9),
        tiles: Some(r.timing.tiles),
        device: Some(info.clone()),
        settings: Some(job.settings),
        ..Summary::cpu(0.0)
    })
}

/// [`render_vulkan_job`] on several devices: the tiles shared among them, a line per device.
fn render_multi_job(
    args: &RenderArgs,
    job: &VulkanJob,
    scene: &Scene,
    rows: std::ops::Range<u32>,
    sink: &mut dyn BandSink,
    summary: &Lines,
) -> Result<Summary> {
    let (w, h) = args.size;
    let progress = Progress::new(1, "tiles");
    let mut assembler = Assembler::new(w, rows.clone(), sink);
    let renderers = job.renderers();
    let rendered = render_multi(
        &renderers,
        scene,
        (w, h),
        rows,
        &job.settings,
        &mut assembler,
        &mut |done, total| {
            progress.bar.set_length(total as u64);
            progress.set(done as u64)
        },
    );
    progress.finish();
    for r in &renderers {
        for warning in r.cache_warnings() {
            say!("warning: {warning}");
        }
    }
    let r = rendered.with_context(|| format!("rendering on {} devices", renderers.len()))?;
    assembler.finish()?;
    for (i, renderer) in renderers.iter().enumerate() {
        let info = renderer.context().info();
        let device = format!("device {i} [{}] {}", info.index, info.name);
        args.gpu.validation.report_of(renderer, Some(&device));
    }
    let ready = r.ready.as_secs_f64();
    summary.line(&format!(
        "compile (scene to pipeline ready, each device its own): {ready:.3} s"
    ));
    let mixed = super::multidevice::is_mixed(&r);
    for (i, s) in r.shares.iter().enumerate() {
        summary.line(&super::multidevice::share_line(i, s, r.tiles, mixed));
    }
    let gpu: Option<f64> = r.shares.iter().map(|s| s.gpu_ns).sum();
    Ok(Summary {
        compile_s: ready,
        render_s: r.render.as_secs_f64(),
        kernel_source: Some(r.shares[0].kernel_source),
        gpu_s: gpu.map(|g| g * 1e-9),
        tiles: Some(r.tiles),
        device: Some(job.info.clone()),
        settings: Some(job.settings),
        shares: Some(r.shares),
        ..Summary::cpu(0.0)
    })
}

fn vulkan_settings(args: &RenderArgs) -> VulkanSettings {
    let a = &args.gpu;
    VulkanSettings {
        precision: args.precision,
        record: record_for(args),
        variant: a.kernel.unwrap_or(Variant::Specialised),
        workgroup: a
            .workgroup
            .map_or(VulkanSettings::default().workgroup, |(x, y)| [x, y]),
        tile: a
            .tile
            .map_or(VulkanSettings::default().tile, |(x, y)| [x, y]),
        ..VulkanSettings::default()
    }
}
