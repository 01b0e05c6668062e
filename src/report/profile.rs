//! The `profile` report: sweeps workgroup sizes × tile sizes for one scene and image size on
//! one device, times each configuration with timestamp queries, and ranks them.
//!
//! Every configuration is checked before any work is submitted ([`configurations`]): workgroups
//! against `maxComputeWorkGroupSize`/`maxComputeWorkGroupInvocations` (through
//! [`crate::gpu::validate_workgroup`]), tiles against zero sizes and the image, and every pair
//! against the device's dispatch limits (through [`Context::plan`]). Then one pipeline per
//! workgroup is built (spec constants), every configuration is warmed up (`warmup` renders)
//! and timed over `repeats` renders. The timed renders go round-robin over the configurations
//! (repeat 1 of every configuration, then repeat 2, ...), so a slow drift of the machine (another
//! process, clock changes) spreads over all configurations instead of biasing the last ones.
//!
//! Every render of every configuration is compared, bit for bit, with the first render of the
//! default configuration ([`default_configuration`]): the dispatch size must never change the
//! image, and [`Entry::differing_pixels`] says whether it did.
//!
//! Times per configuration ([`Entry`]): the frame's GPU time (first dispatch start to last
//! dispatch end, from timestamps), the kernel time (the sum of the dispatches' own times), the
//! host wall time of the dispatch (setup, submissions, fence waits, read-back), as median, min
//! and max over the repeats; rays per second; and two per-dispatch overheads, defined in
//! [`Entry::host_overhead_per_dispatch_ns`] and [`Entry::gpu_gap_per_dispatch_ns`]. Across
//! configurations, [`Profile::overhead_wall`]/[`Profile::overhead_gpu`] estimate the cost of one
//! more dispatch by a regression of time against the number of dispatches at a fixed image
//! ([`OverheadFit`]).
//!
//! The [`Profile`] is plain data: [`Profile::table`] prints it ranked, [`Profile::to_csv`] and
//! [`Profile::to_json`] serialise it, [`Profile::heat_map`] draws workgroup × tile as a PNG, and
//! [`Profile::tuning_entry`] makes the tuning cache entry of the best configuration.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use image::RgbImage;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use serde::Serialize;

use super::plot::{FAMILY, ensure_font};
use crate::Precision;
use crate::abi::PixelRecord;
use crate::codegen::{self, Variant};
use crate::frame::Outcome;
use crate::gpu::{self, Context, DeviceInfo, DispatchConfig, GpuError, GpuRender, Kernel};
use crate::render::{RenderError, VulkanRenderer, VulkanSettings};
use crate::scene::Scene;
use crate::tuning::{TuningEntry, TuningKey};

/// Errors of the profile report.
#[derive(Debug, thiserror::Error)]
pub enum ProfileError {
    /// The sweep itself is malformed (no workgroups, no repeats, ...).
    #[error("invalid profile: {0}")]
    Invalid(String),
    /// A tile is larger than the image.
    #[error(
        "invalid tile {}×{}: larger than the {width}×{height} image (the largest tile is the \
         whole image, {width}×{height})", tile[0], tile[1]
    )]
    TileLargerThanImage {
        /// The tile.
        tile: [u32; 2],
        /// Image width.
        width: u32,
        /// Image height.
        height: u32,
    },
    /// A workgroup or tile the device refuses, or a failed render.
    #[error(transparent)]
    Gpu(#[from] GpuError),
    /// Compiling the kernel or building a pipeline failed.
    #[error(transparent)]
    Render(#[from] RenderError),
    /// A report file could not be written.
    #[error("cannot write {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Result of the profile report.
pub type Result<T, E = ProfileError> = std::result::Result<T, E>;

/// Which time ranks the configurations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum RankBy {
    /// The frame's GPU time from timestamps (falls back to wall time without timestamps).
    #[default]
    Gpu,
    /// The host wall time of the dispatch.
    Wall,
}

impl std::fmt::Display for RankBy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RankBy::Gpu => "gpu",
            RankBy::Wall => "wall",
        })
    }
}

/// One dispatch configuration.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct Configuration {
    /// Workgroup size (x, y).
    pub workgroup: [u32; 2],
    /// Tile size (at most the image).
    pub tile: [u32; 2],
}

impl std::fmt::Display for Configuration {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "workgroup {}x{}, tile {}x{}",
            self.workgroup[0], self.workgroup[1], self.tile[0], self.tile[1]
        )
    }
}

/// The configuration `render` uses without flags: [`VulkanSettings::default`]'s workgroup and
/// tile, the tile clamped to the image (as every render clamps it).
pub fn default_configuration(width: u32, height: u32) -> Configuration {
    let d = VulkanSettings::default();
    Configuration {
        workgroup: d.workgroup,
        tile: [d.tile[0].min(width), d.tile[1].min(height)],
    }
}

/// The workgroup sizes swept by default, from 1×1 up to the device's limits, square and not:
/// 1×1, 4×4, 8×4, 8×8, 16×8, 16×16, 32×8, 64×1, 32×32, 256×1 and the widest row the device
/// allows (`min(maxComputeWorkGroupSize[0], maxComputeWorkGroupInvocations)`×1, 1024×1 on
/// lavapipe), keeping those the device accepts.
pub fn default_workgroups(info: &DeviceInfo) -> Vec<[u32; 2]> {
    let widest = info.max_compute_work_group_size[0].min(info.max_compute_work_group_invocations);
    let mut out: Vec<[u32; 2]> = Vec::new();
    for wg in [
        [1, 1],
        [4, 4],
        [8, 4],
        [8, 8],
        [16, 8],
        [16, 16],
        [32, 8],
        [64, 1],
        [32, 32],
        [256, 1],
        [widest, 1],
    ] {
        if gpu::validate_workgroup(info, wg).is_ok() && !out.contains(&wg) {
            out.push(wg);
        }
    }
    out
}

/// The tile sizes swept by default: squares from 64×64 doubling while they fit the image, then
/// the whole image (only the whole image when it is narrower or shorter than 64).
pub fn default_tiles(width: u32, height: u32) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    let mut s = 64u32;
    while s <= width && s <= height {
        if [s, s] != [width, height] {
            out.push([s, s]);
        }
        s = match s.checked_mul(2) {
            Some(n) => n,
            None => break,
        };
    }
    out.push([width, height]);
    out
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct ProfileSpec {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Kernel precision.
    pub precision: Precision,
    /// Kernel variant.
    pub variant: Variant,
    /// Workgroup sizes (the columns of the grid).
    pub workgroups: Vec<[u32; 2]>,
    /// Tile sizes (the rows of the grid), each at most the image.
    pub tiles: Vec<[u32; 2]>,
    /// Untimed renders per configuration before the timed ones.
    pub warmup: u32,
    /// Timed renders per configuration.
    pub repeats: u32,
    /// Tiles per command buffer ([`DispatchConfig::tiles_per_batch`]).
    pub tiles_per_batch: u32,
    /// Command buffers in flight ([`DispatchConfig::in_flight`]).
    pub in_flight: u32,
    /// Which time ranks the configurations.
    pub rank_by: RankBy,
}

impl ProfileSpec {
    /// The default sweep of a `width`×`height` image on a device: [`default_workgroups`] ×
    /// [`default_tiles`] (keeping the tiles every one of those workgroups can dispatch), one
    /// warm-up, five repeats, the render's batching, ranked by GPU time.
    pub fn new(ctx: &Context, width: u32, height: u32) -> ProfileSpec {
        let d = VulkanSettings::default();
        let workgroups = default_workgroups(ctx.info());
        let config = |tile| DispatchConfig {
            tile,
            tiles_per_batch: d.tiles_per_batch,
            in_flight: d.in_flight,
            flags: 0,
        };
        let tiles = default_tiles(width, height)
            .into_iter()
            .filter(|&t| {
                workgroups
                    .iter()
                    .all(|&wg| ctx.plan(width, height, wg, &config(t)).is_ok())
            })
            .collect();
        ProfileSpec {
            width,
            height,
            precision: Precision::F32,
            variant: Variant::Specialised,
            workgroups,
            tiles,
            warmup: 1,
            repeats: 5,
            tiles_per_batch: d.tiles_per_batch,
            in_flight: d.in_flight,
            rank_by: RankBy::Gpu,
        }
    }

    fn dispatch(&self, tile: [u32; 2], flags: u32) -> DispatchConfig {
        DispatchConfig {
            tile,
            tiles_per_batch: self.tiles_per_batch,
            in_flight: self.in_flight,
            flags,
        }
    }
}

fn dedup(list: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let mut out: Vec<[u32; 2]> = Vec::with_capacity(list.len());
    for &v in list {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// Checks a sweep against the device and the image, without creating any Vulkan object, and
/// returns its configurations: the grid (workgroup-major, duplicates dropped), then the
/// default configuration when it is not on the grid.
pub fn configurations(ctx: &Context, spec: &ProfileSpec) -> Result<Vec<Configuration>> {
    let info = ctx.info();
    let (w, h) = (spec.width, spec.height);
    if w == 0 || h == 0 {
        return Err(GpuError::InvalidDispatch(format!(
            "image size {w}×{h}: width and height must be at least 1"
        ))
        .into());
    }
    if spec.workgroups.is_empty() {
        return Err(ProfileError::Invalid("no workgroup sizes to sweep".into()));
    }
    if spec.tiles.is_empty() {
        return Err(ProfileError::Invalid("no tile sizes to sweep".into()));
    }
    if spec.repeats == 0 {
        return Err(ProfileError::Invalid(
            "repeats must be at least 1 (a configuration needs a timed render)".into(),
        ));
    }
    if spec.precision == Precision::F64 && !info.shader_float64 {
        return Err(RenderError::Unsupported {
            device: info.name.clone(),
            what: "f64 needs shaderFloat64, which this device lacks (use --precision f32)".into(),
        }
        .into());
    }
    let workgroups = dedup(&spec.workgroups);
    let tiles = dedup(&spec.tiles);
    for &wg in &workgroups {
        gpu::validate_workgroup(info, wg)?;
    }
    for &tile in &tiles {
        if tile[0] == 0 || tile[1] == 0 {
            return Err(GpuError::InvalidTile {
                tile,
                reason: "width and height must be at least 1".into(),
            }
            .into());
        }
        if tile[0] > w || tile[1] > h {
            return Err(ProfileError::TileLargerThanImage {
                tile,
                width: w,
                height: h,
            });
        }
    }
    let mut out = Vec::with_capacity(workgroups.len() * tiles.len() + 1);
    for &workgroup in &workgroups {
        for &tile in &tiles {
            out.push(Configuration { workgroup, tile });
        }
    }
    let default = default_configuration(w, h);
    if !out.contains(&default) {
        out.push(default);
    }
    for c in &out {
        ctx.plan(w, h, c.workgroup, &spec.dispatch(c.tile, 0))?;
    }
    Ok(out)
}

/// One render of the sweep, as it finishes.
#[derive(Debug)]
pub struct Observation<'a> {
    /// The configuration rendered.
    pub config: Configuration,
    /// Whether it was a timed render (else a warm-up).
    pub timed: bool,
    /// The render.
    pub render: &'a GpuRender,
    /// Renders finished so far (this one included).
    pub done: usize,
    /// Renders in the sweep.
    pub total: usize,
}

/// Median, min and max of a time over the repeats, in nanoseconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Median (the mean of the two middle samples for an even count).
    pub median_ns: f64,
    /// Smallest sample.
    pub min_ns: f64,
    /// Largest sample.
    pub max_ns: f64,
    /// Every sample, in repeat order.
    pub samples_ns: Vec<f64>,
}

impl Stats {
    /// Statistics of at least one sample.
    pub fn of(samples: &[f64]) -> Stats {
        assert!(!samples.is_empty(), "statistics of no samples");
        let mut s = samples.to_vec();
        s.sort_by(f64::total_cmp);
        let n = s.len();
        let median = if n % 2 == 1 {
            s[n / 2]
        } else {
            (s[n / 2 - 1] + s[n / 2]) / 2.0
        };
        Stats {
            median_ns: median,
            min_ns: s[0],
            max_ns: s[n - 1],
            samples_ns: samples.to_vec(),
        }
    }
}

/// The measurements of one configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Entry {
    /// The configuration.
    pub config: Configuration,
    /// Dispatches (tiles) per frame.
    pub tiles: usize,
    /// Command buffers per frame.
    pub batches: usize,
    /// Whether it is a cell of the workgroup × tile grid (the default may not be).
    pub on_grid: bool,
    /// Whether it is the [`default_configuration`].
    pub is_default: bool,
    /// The frame's GPU time: first dispatch's start timestamp to the last dispatch's end
    /// (`None` without timestamps). Includes the GPU's idle gaps between batches.
    pub gpu: Option<Stats>,
    /// The sum of the dispatches' own times (end − start timestamp of each tile).
    pub kernel: Option<Stats>,
    /// Host wall time of the dispatch: setup, recording, submission, fence waits, read-back
    /// (not kernel compilation or pipeline creation).
    pub wall: Stats,
    /// Pixels per second at the median GPU time.
    pub gpu_rays_per_s: Option<f64>,
    /// Pixels per second at the median wall time.
    pub wall_rays_per_s: f64,
    /// (median wall − median kernel time) / dispatches: host time per dispatch that is not
    /// spent inside a kernel (recording, submission, waiting, read-back and setup, charged to
    /// the dispatches of the frame).
    pub host_overhead_per_dispatch_ns: Option<f64>,
    /// max(0, median GPU time − median kernel time) / dispatches: how long the device sat idle
    /// between dispatches, per dispatch (0 where dispatches overlap on the device).
    pub gpu_gap_per_dispatch_ns: Option<f64>,
    /// The default's median / this median, of the ranking time (> 1: faster than the default).
    pub speedup: f64,
    /// The same ratio of the wall times.
    pub speedup_wall: f64,
    /// The most pixels of any of its renders whose record (colour, depth, steps, material,
    /// outcome) differs bit-wise from the default configuration's first render.
    pub differing_pixels: usize,
    /// The most pixels of any of its renders that the driver did not let the kernel finish
    /// ([`crate::frame::Outcome::LoopLimit`]).
    pub loop_limited_pixels: usize,
}

/// An estimate of the time one more dispatch costs. For each workgroup, the median time of its
/// configurations is fitted by least squares against the number of dispatches per frame
/// (`time = a + b · dispatches`) across the tile sizes: the image, and so the pixels shaded,
/// are the same, so the slope `b` is what each further dispatch adds. The estimate is the
/// median of the workgroups' slopes (robust to one noisy workgroup). It captures every cost
/// that grows with the number of dispatches (recording, submission, launch, partial workgroups
/// at tile edges, less overlap with read-back) and whatever else the tile size changes (memory
/// locality, parallelism inside a dispatch): a negative slope means fewer, larger tiles were
/// slower.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OverheadFit {
    /// Nanoseconds per additional dispatch: the median of [`OverheadFit::per_workgroup`].
    pub ns_per_dispatch: f64,
    /// The fit of each workgroup with at least two different dispatch counts.
    pub per_workgroup: Vec<WorkgroupSlope>,
}

/// The fit of one workgroup's times against its dispatch counts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WorkgroupSlope {
    /// The workgroup.
    pub workgroup: [u32; 2],
    /// The slope, nanoseconds per dispatch.
    pub ns_per_dispatch: f64,
    /// The intercept, nanoseconds (the time the fit gives for zero dispatches).
    pub intercept_ns: f64,
    /// Share of the variance of the times the line explains (0..=1).
    pub r_squared: f64,
    /// Configurations (tile sizes) fitted.
    pub points: usize,
}

/// The compile and pipeline creation time of one workgroup's kernel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PipelineTime {
    /// Workgroup size.
    pub workgroup: [u32; 2],
    /// Pipeline creation time in milliseconds (0 when the pipeline was cached).
    pub pipeline_ms: f64,
}

/// The device a profile ran on.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DeviceSummary {
    /// Device name.
    pub name: String,
    /// Device type.
    pub device_type: String,
    /// `deviceUUID`.
    pub device_uuid: String,
    /// Driver name.
    pub driver_name: String,
    /// Driver information.
    pub driver_info: String,
    /// Decoded `driverVersion`.
    pub driver_version: String,
    /// Default subgroup size (0 when unknown).
    pub subgroup_size: u32,
}

/// A finished sweep.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Profile {
    /// The scene's name (its file, or "built-in seed scene").
    pub scene: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The tuning cache key of this device, driver, scene, size class, precision and variant.
    pub key: TuningKey,
    /// The device.
    pub device: DeviceSummary,
    /// Whether GPU times come from timestamps (else only wall times exist).
    pub timestamps: bool,
    /// Warm-up renders per configuration.
    pub warmup: u32,
    /// Timed renders per configuration.
    pub repeats: u32,
    /// Tiles per command buffer.
    pub tiles_per_batch: u32,
    /// Command buffers in flight.
    pub in_flight: u32,
    /// The time that ranks the entries ([`RankBy::Wall`] when asked for GPU time without
    /// timestamps).
    pub rank_by: RankBy,
    /// Scene → SPIR-V time in milliseconds (0 when cached).
    pub compile_ms: f64,
    /// Pipeline creation per workgroup.
    pub pipelines: Vec<PipelineTime>,
    /// The grid's workgroups (heat map columns), in sweep order.
    pub workgroups: Vec<[u32; 2]>,
    /// The grid's tiles (heat map rows), in sweep order.
    pub tiles: Vec<[u32; 2]>,
    /// Every configuration, fastest first.
    pub entries: Vec<Entry>,
    /// The per-dispatch overhead in wall time, when the sweep has two tile counts.
    pub overhead_wall: Option<OverheadFit>,
    /// The per-dispatch overhead in GPU time, when the sweep has two tile counts and timestamps.
    pub overhead_gpu: Option<OverheadFit>,
    /// The median, over the configurations with more than one dispatch, of
    /// [`Entry::gpu_gap_per_dispatch_ns`]: how long the device idles per dispatch.
    pub gpu_idle_per_dispatch_ns: Option<f64>,
    /// The host's one-minute load average before and after the sweep (`/proc/loadavg`; `None`
    /// where the system has none): a load above [`Profile::host_cores`] means other processes
    /// competed for the CPU, and on a CPU device (lavapipe) for the "GPU" too.
    pub load_average: Option<[f64; 2]>,
    /// Logical CPU cores of the host.
    pub host_cores: usize,
}

#[derive(Default, Clone)]
struct Samples {
    gpu: Vec<f64>,
    kernel: Vec<f64>,
    wall: Vec<f64>,
    tiles: usize,
    batches: usize,
    differing: usize,
    loop_limited: usize,
}

fn same_bits(a: &PixelRecord, b: &PixelRecord) -> bool {
    a.rgba.map(f32::to_bits) == b.rgba.map(f32::to_bits)
        && a.t.to_bits() == b.t.to_bits()
        && a.steps == b.steps
        && a.material == b.material
        && a.outcome == b.outcome
}

/// Pixels whose records differ bit-wise (all of them when the sizes differ).
pub fn differing_records(a: &[PixelRecord], b: &[PixelRecord]) -> usize {
    if a.len() != b.len() {
        return a.len().max(b.len());
    }
    a.iter().zip(b).filter(|(x, y)| !same_bits(x, y)).count()
}

/// Runs the sweep. Everything is validated first ([`configurations`]); then the kernels are
/// built (one pipeline per workgroup), the default configuration renders first (its first
/// render is the reference image), every configuration is warmed up, and the timed renders go
/// round-robin. `observe` sees every render as it finishes.
pub fn run(
    renderer: &VulkanRenderer,
    scene: &Scene,
    scene_name: &str,
    spec: &ProfileSpec,
    observe: &mut dyn FnMut(&Observation<'_>),
) -> Result<Profile> {
    let ctx = renderer.context();
    let configs = configurations(ctx, spec)?;
    let load_before = super::machine::load_average();
    let (w, h) = (spec.width, spec.height);
    let default = default_configuration(w, h);
    let default_index = configs
        .iter()
        .position(|c| *c == default)
        .expect("configurations() always includes the default");
    let grid_workgroups = dedup(&spec.workgroups);
    let grid_tiles = dedup(&spec.tiles);

    // One kernel per workgroup.
    let mut workgroups: Vec<[u32; 2]> = Vec::new();
    for c in &configs {
        if !workgroups.contains(&c.workgroup) {
            workgroups.push(c.workgroup);
        }
    }
    let mut kernels: Vec<Arc<Kernel>> = Vec::with_capacity(workgroups.len());
    let mut pipelines = Vec::with_capacity(workgroups.len());
    let mut compile = Duration::ZERO;
    for &workgroup in &workgroups {
        let settings = VulkanSettings {
            precision: spec.precision,
            variant: spec.variant,
            workgroup,
            ..VulkanSettings::default()
        };
        let (kernel, c, p) = renderer.prepare(scene, &settings)?;
        compile += c;
        pipelines.push(PipelineTime {
            workgroup,
            pipeline_ms: p.as_secs_f64() * 1e3,
        });
        kernels.push(kernel);
    }
    let kernel_of = |c: &Configuration| {
        let i = workgroups
            .iter()
            .position(|&wg| wg == c.workgroup)
            .expect("a kernel per workgroup");
        kernels[i].clone()
    };
    let flags = codegen::runtime_flags(&scene.analyse(), scene);

    // The default renders first in each pass, so its first render is the reference.
    let mut order: Vec<usize> = vec![default_index];
    order.extend((0..configs.len()).filter(|&i| i != default_index));
    let total = configs.len() * (spec.warmup + spec.repeats) as usize;
    let mut done = 0usize;
    let mut reference: Option<Vec<PixelRecord>> = None;
    let mut samples = vec![Samples::default(); configs.len()];
    for pass in 0..spec.warmup + spec.repeats {
        let timed = pass >= spec.warmup;
        for &i in &order {
            let c = configs[i];
            let kernel = kernel_of(&c);
            let r = ctx.render(&kernel, w, h, &spec.dispatch(c.tile, flags), &mut |_, _| {})?;
            drop(kernel);
            let reference = reference.get_or_insert_with(|| r.records.clone());
            let s = &mut samples[i];
            s.differing = s.differing.max(differing_records(reference, &r.records));
            let cut = r.records.iter();
            let cut = cut
                .filter(|p| p.outcome == Outcome::LoopLimit as u32)
                .count();
            s.loop_limited = s.loop_limited.max(cut);
            s.tiles = r.timing.tiles;
            s.batches = r.timing.batches;
            if timed {
                s.wall.push(r.timing.wall.as_secs_f64() * 1e9);
                if let (Some(span), Some(sum)) = (r.timing.gpu_span_ns, r.timing.gpu_sum_ns) {
                    s.gpu.push(span);
                    s.kernel.push(sum);
                }
            }
            done += 1;
            observe(&Observation {
                config: c,
                timed,
                render: &r,
                done,
                total,
            });
        }
    }
    drop(kernels);

    let timestamps = samples.iter().all(|s| s.gpu.len() == s.wall.len());
    let rank_by = if timestamps {
        spec.rank_by
    } else {
        RankBy::Wall
    };
    let pixels = f64::from(w) * f64::from(h);
    let mut entries: Vec<Entry> = configs
        .iter()
        .zip(&samples)
        .map(|(&config, s)| {
            let wall = Stats::of(&s.wall);
            let gpu = timestamps.then(|| Stats::of(&s.gpu));
            let kernel = timestamps.then(|| Stats::of(&s.kernel));
            let n = s.tiles as f64;
            let host = kernel.as_ref().map(|k| (wall.median_ns - k.median_ns) / n);
            let gap = match (&gpu, &kernel) {
                (Some(g), Some(k)) => Some((g.median_ns - k.median_ns).max(0.0) / n),
                _ => None,
            };
            Entry {
                config,
                tiles: s.tiles,
                batches: s.batches,
                on_grid: grid_workgroups.contains(&config.workgroup)
                    && grid_tiles.contains(&config.tile),
                is_default: config == default,
                gpu_rays_per_s: gpu.as_ref().map(|g| pixels / (g.median_ns * 1e-9)),
                wall_rays_per_s: pixels / (wall.median_ns * 1e-9),
                gpu,
                kernel,
                wall,
                host_overhead_per_dispatch_ns: host,
                gpu_gap_per_dispatch_ns: gap,
                speedup: 1.0,
                speedup_wall: 1.0,
                differing_pixels: s.differing,
                loop_limited_pixels: s.loop_limited,
            }
        })
        .collect();
    let metric = |e: &Entry| rank_metric(e, rank_by);
    let base = metric(&entries[default_index]);
    let base_wall = entries[default_index].wall.median_ns;
    for e in &mut entries {
        e.speedup = base / metric(e);
        e.speedup_wall = base_wall / e.wall.median_ns;
    }
    entries.sort_by(|a, b| {
        metric(a)
            .total_cmp(&metric(b))
            .then_with(|| a.config.cmp(&b.config))
    });
    let overhead_wall = overhead_fit(&entries, |e| Some(e.wall.median_ns));
    let overhead_gpu = overhead_fit(&entries, |e| e.gpu.as_ref().map(|g| g.median_ns));
    let gaps: Vec<f64> = entries
        .iter()
        .filter(|e| e.tiles > 1)
        .filter_map(|e| e.gpu_gap_per_dispatch_ns)
        .collect();
    let gpu_idle_per_dispatch_ns = (!gaps.is_empty()).then(|| Stats::of(&gaps).median_ns);
    let info = ctx.info();
    Ok(Profile {
        scene: scene_name.to_string(),
        width: w,
        height: h,
        key: TuningKey::new(info, scene, w, h, spec.precision, spec.variant),
        device: DeviceSummary {
            name: info.name.clone(),
            device_type: info.device_type.clone(),
            device_uuid: info.device_uuid.clone(),
            driver_name: info.driver_name.clone(),
            driver_info: info.driver_info.clone(),
            driver_version: info.driver_version.clone(),
            subgroup_size: info.subgroup_size,
        },
        timestamps,
        warmup: spec.warmup,
        repeats: spec.repeats,
        tiles_per_batch: spec.tiles_per_batch,
        in_flight: spec.in_flight,
        rank_by,
        compile_ms: compile.as_secs_f64() * 1e3,
        pipelines,
        workgroups: grid_workgroups,
        tiles: grid_tiles,
        entries,
        overhead_wall,
        overhead_gpu,
        gpu_idle_per_dispatch_ns,
        load_average: load_before
            .zip(super::machine::load_average())
            .map(|(a, b)| [a, b]),
        host_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
    })
}

fn rank_metric(e: &Entry, rank_by: RankBy) -> f64 {
    match (rank_by, &e.gpu) {
        (RankBy::Gpu, Some(g)) => g.median_ns,
        _ => e.wall.median_ns,
    }
}

/// The per-workgroup regressions of a time on the number of dispatches, and their median.
fn overhead_fit(entries: &[Entry], time: impl Fn(&Entry) -> Option<f64>) -> Option<OverheadFit> {
    let groups: BTreeSet<[u32; 2]> = entries
        .iter()
        .filter(|e| e.on_grid)
        .map(|e| e.config.workgroup)
        .collect();
    let mut per_workgroup = Vec::new();
    for workgroup in groups {
        let pts: Vec<(f64, f64)> = entries
            .iter()
            .filter(|e| e.on_grid && e.config.workgroup == workgroup)
            .filter_map(|e| time(e).map(|t| (e.tiles as f64, t)))
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        if pts.len() < 2 || sxx == 0.0 {
            continue;
        }
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
        let slope = sxy / sxx;
        per_workgroup.push(WorkgroupSlope {
            workgroup,
            ns_per_dispatch: slope,
            intercept_ns: my - slope * mx,
            r_squared: if syy > 0.0 {
                sxy * sxy / (sxx * syy)
            } else {
                1.0
            },
            points: pts.len(),
        });
    }
    if per_workgroup.is_empty() {
        return None;
    }
    let slopes: Vec<f64> = per_workgroup.iter().map(|s| s.ns_per_dispatch).collect();
    Some(OverheadFit {
        ns_per_dispatch: Stats::of(&slopes).median_ns,
        per_workgroup,
    })
}

fn ms(ns: f64) -> f64 {
    ns * 1e-6
}

fn pair(v: [u32; 2]) -> String {
    format!("{}x{}", v[0], v[1])
}

/// The paths [`Profile::write`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The CSV table.
    pub csv: PathBuf,
    /// The JSON profile.
    pub json: PathBuf,
    /// The heat map.
    pub png: PathBuf,
}

impl Profile {
    /// The fastest configuration.
    pub fn best(&self) -> &Entry {
        &self.entries[0]
    }

    /// The default configuration's entry.
    pub fn default_entry(&self) -> &Entry {
        self.entries
            .iter()
            .find(|e| e.is_default)
            .expect("a profile always measures the default")
    }

    /// The rank (1 = fastest) of the default configuration.
    pub fn default_rank(&self) -> usize {
        1 + self
            .entries
            .iter()
            .position(|e| e.is_default)
            .expect("a profile always measures the default")
    }

    /// The entries whose image differs from the default's.
    pub fn mismatches(&self) -> Vec<&Entry> {
        self.entries
            .iter()
            .filter(|e| e.differing_pixels > 0)
            .collect()
    }

    /// The entries with pixels the driver did not let the kernel finish.
    pub fn loop_limited(&self) -> Vec<&Entry> {
        self.entries
            .iter()
            .filter(|e| e.loop_limited_pixels > 0)
            .collect()
    }

    /// The median of the ranking time of an entry, in nanoseconds.
    pub fn ranked_ns(&self, e: &Entry) -> f64 {
        rank_metric(e, self.rank_by)
    }

    /// The entry of a configuration.
    pub fn entry(&self, config: Configuration) -> Option<&Entry> {
        self.entries.iter().find(|e| e.config == config)
    }

    /// The ranked table, one line per configuration.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:>4}  {:<9}  {:<9}  {:>5}  {:>26}  {:>9}  {:>9}  {:>8}  {:>6}  {:>12}  {:>12}\n",
            "rank",
            "workgroup",
            "tile",
            "tiles",
            "GPU ms median [min, max]",
            "kernel ms",
            "wall ms",
            "Mrays/s",
            "vs def",
            "host µs/disp",
            "idle µs/disp"
        );
        for (i, e) in self.entries.iter().enumerate() {
            let gpu = e
                .gpu
                .as_ref()
                .map(|g| {
                    format!(
                        "{:.3} [{:.3}, {:.3}]",
                        ms(g.median_ns),
                        ms(g.min_ns),
                        ms(g.max_ns)
                    )
                })
                .unwrap_or_else(|| "-".into());
            let kernel = e
                .kernel
                .as_ref()
                .map(|k| format!("{:.3}", ms(k.median_ns)))
                .unwrap_or_else(|| "-".into());
            let rays = match (self.rank_by, e.gpu_rays_per_s) {
                (RankBy::Gpu, Some(r)) => r,
                _ => e.wall_rays_per_s,
            };
            let us = |v: Option<f64>| {
                v.map(|v| format!("{:.1}", v * 1e-3))
                    .unwrap_or_else(|| "-".into())
            };
            out += &format!(
                "{:>4}  {:<9}  {:<9}  {:>5}  {:>26}  {:>9}  {:>9.3}  {:>8.3}  {:>5.2}x  {:>12}  {:>12}{}{}\n",
                i + 1,
                pair(e.config.workgroup),
                pair(e.config.tile),
                e.tiles,
                gpu,
                kernel,
                ms(e.wall.median_ns),
                rays * 1e-6,
                e.speedup,
                us(e.host_overhead_per_dispatch_ns),
                us(e.gpu_gap_per_dispatch_ns),
                if e.is_default { "  (default)" } else { "" },
                if e.differing_pixels > 0 {
                    format!("  IMAGE DIFFERS in {} pixels", e.differing_pixels)
                } else {
                    String::new()
                },
            );
            if e.loop_limited_pixels > 0 {
                out.pop();
                out += &format!(
                    "  NOT COMPUTED: {} pixels (driver loop limit)\n",
                    e.loop_limited_pixels
                );
            }
        }
        out
    }

    /// The conclusions: the best configuration and its speed-up over the default, the
    /// per-dispatch overhead, and whether every image matched the default's.
    pub fn summary(&self) -> String {
        let best = self.best();
        let def = self.default_entry();
        let what = match self.rank_by {
            RankBy::Gpu => "GPU",
            RankBy::Wall => "wall",
        };
        let spread = |e: &Entry| match (self.rank_by, &e.gpu) {
            (RankBy::Gpu, Some(g)) => (g.min_ns, g.max_ns),
            _ => (e.wall.min_ns, e.wall.max_ns),
        };
        let verdict = if best.is_default {
            "the default is the fastest configuration measured".to_string()
        } else if spread(best).1 < spread(def).0 {
            "clear: its slowest run beat the default's fastest".to_string()
        } else {
            "within noise: its run range overlaps the default's".to_string()
        };
        let mut out = format!(
            "best: {} — median {what} {:.3} ms, {:.2}x the speed of the default ({}: {:.3} ms, rank {} of {}); {verdict}\n",
            best.config,
            ms(self.ranked_ns(best)),
            best.speedup,
            def.config,
            ms(self.ranked_ns(def)),
            self.default_rank(),
            self.entries.len()
        );
        let fit = |f: &Option<OverheadFit>, name: &str| match f {
            Some(f) => {
                let (lo, hi) = f
                    .per_workgroup
                    .iter()
                    .map(|s| s.ns_per_dispatch)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    });
                format!(
                    "{name} {:.1} µs (workgroups range {:.1} to {:.1})",
                    f.ns_per_dispatch * 1e-3,
                    lo * 1e-3,
                    hi * 1e-3
                )
            }
            None => format!("{name} n/a"),
        };
        if let Some(f) = &self.overhead_wall {
            out += &format!(
                "per-dispatch overhead (median over {} workgroups of the slope of median time \
                 against dispatches per frame, same image): {}, {}\n",
                f.per_workgroup.len(),
                fit(&self.overhead_wall, "wall"),
                fit(&self.overhead_gpu, "GPU")
            );
        }
        if let Some(idle) = self.gpu_idle_per_dispatch_ns {
            out += &format!(
                "device idle between dispatches ((frame GPU time − kernel time) / dispatches, median \
                 over the configurations with several dispatches): {:.1} µs per dispatch\n",
                idle * 1e-3
            );
        }
        if let Some([a, b]) = self.load_average {
            if a.max(b) > self.host_cores as f64 {
                out += &format!(
                    "note: the host was busy (load average {a:.1} before, {b:.1} after, on {} \
                     cores): other processes competed for the CPU, so times are noisy; compare \
                     the [min, max] ranges before trusting a ranking\n",
                    self.host_cores
                );
            }
        }
        let idle: Vec<String> = self
            .workgroups
            .iter()
            .filter(|&&wg| {
                let d = &self.device;
                crate::render::workgroup_note(&d.device_type, d.subgroup_size, wg).is_some()
            })
            .map(|&wg| pair(wg))
            .collect();
        if !idle.is_empty() {
            out += &format!(
                "note: workgroups {} leave SIMD lanes idle on this device (subgroups of {}{}); \
                 the kernel keeps those lanes out of its work, so their images are the same\n",
                idle.join(", "),
                self.device.subgroup_size,
                if self.device.device_type == "cpu" {
                    ", filled one workgroup row at a time"
                } else {
                    ""
                }
            );
        }
        let cut = self.loop_limited();
        if !cut.is_empty() {
            out += &format!(
                "not computed: {} configurations have pixels the driver ended the kernel's loops \
                 in before they were done (its loop limit), so their images are no measurement \
                 of the scene: {}\n",
                cut.len(),
                cut.iter()
                    .map(|e| format!("{} ({} pixels)", e.config, e.loop_limited_pixels))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        let bad = self.mismatches();
        if bad.is_empty() {
            out += &format!(
                "images: every render of all {} configurations is bit-identical to the default's\n",
                self.entries.len()
            );
        } else {
            out += &format!(
                "images: {} configurations rendered a different image than the default (a bug): {}\n",
                bad.len(),
                bad.iter()
                    .map(|e| format!("{} ({} pixels)", e.config, e.differing_pixels))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        out
    }

    /// The entries as CSV (ranked; times in milliseconds, overheads in microseconds; empty
    /// fields where there are no timestamps).
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "rank,workgroup_x,workgroup_y,tile_w,tile_h,tiles,batches,default,on_grid,\
             gpu_median_ms,gpu_min_ms,gpu_max_ms,kernel_median_ms,wall_median_ms,wall_min_ms,\
             wall_max_ms,gpu_mrays_per_s,wall_mrays_per_s,speedup,speedup_wall,\
             host_overhead_per_dispatch_us,gpu_gap_per_dispatch_us,differing_pixels\n",
        );
        let opt = |v: Option<f64>| v.map(|v| format!("{v}")).unwrap_or_default();
        for (i, e) in self.entries.iter().enumerate() {
            let g = e.gpu.as_ref();
            let row = [
                (i + 1).to_string(),
                e.config.workgroup[0].to_string(),
                e.config.workgroup[1].to_string(),
                e.config.tile[0].to_string(),
                e.config.tile[1].to_string(),
                e.tiles.to_string(),
                e.batches.to_string(),
                e.is_default.to_string(),
                e.on_grid.to_string(),
                opt(g.map(|g| ms(g.median_ns))),
                opt(g.map(|g| ms(g.min_ns))),
                opt(g.map(|g| ms(g.max_ns))),
                opt(e.kernel.as_ref().map(|k| ms(k.median_ns))),
                format!("{}", ms(e.wall.median_ns)),
                format!("{}", ms(e.wall.min_ns)),
                format!("{}", ms(e.wall.max_ns)),
                opt(e.gpu_rays_per_s.map(|r| r * 1e-6)),
                format!("{}", e.wall_rays_per_s * 1e-6),
                format!("{}", e.speedup),
                format!("{}", e.speedup_wall),
                opt(e.host_overhead_per_dispatch_ns.map(|v| v * 1e-3)),
                opt(e.gpu_gap_per_dispatch_ns.map(|v| v * 1e-3)),
                e.differing_pixels.to_string(),
            ];
            out += &row.join(",");
            out.push('\n');
        }
        out
    }

    /// The profile as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a profile serialises")
    }

    /// The heat map: one cell per workgroup (column) × tile (row), coloured by speed relative
    /// to the fastest cell (bright = fast), labelled with the median ranking time and the
    /// speed-up over the default; the best cell is outlined in red, the default's in white.
    pub fn heat_map(&self) -> RgbImage {
        ensure_font();
        let (cw, ch) = (104i32, 56i32);
        let (left, top, bottom, right) = (96i32, 78i32, 44i32, 16i32);
        let nx = self.workgroups.len() as i32;
        let ny = self.tiles.len() as i32;
        let width = (left + cw * nx + right).max(560) as u32;
        let height = (top + ch * ny + bottom) as u32;
        let mut buf = vec![0u8; width as usize * height as usize * 3];
        let best_ns = self
            .entries
            .iter()
            .filter(|e| e.on_grid)
            .map(|e| self.ranked_ns(e))
            .fold(f64::INFINITY, f64::min);
        {
            let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
            // Drawing into a memory buffer of the right size cannot fail; errors are ignored so
            // that a font problem costs text, not the report.
            let _ = root.fill(&WHITE);
            let font = |size: f64| (FAMILY, size).into_font();
            let centre = Pos::new(HPos::Center, VPos::Center);
            let what = match self.rank_by {
                RankBy::Gpu => "GPU",
                RankBy::Wall => "wall",
            };
            let title = format!(
                "{} {}x{} on {}",
                self.scene, self.width, self.height, self.device.name
            );
            let _ = root.draw(&Text::new(title, (10, 8), font(15.0).color(&BLACK)));
            let sub = format!(
                "median {what} time of {} repeats; colour = speed vs the fastest cell; ×: speed-up over the default",
                self.repeats
            );
            let _ = root.draw(&Text::new(sub, (10, 30), font(12.0).color(&BLACK)));
            let _ = root.draw(&Text::new(
                "red frame: best, white frame: default",
                (10, 48),
                font(12.0).color(&BLACK),
            ));
            for (ix, &wg) in self.workgroups.iter().enumerate() {
                let x = left + cw * ix as i32 + cw / 2;
                let _ = root.draw(&Text::new(
                    pair(wg),
                    (x, top + ch * ny + 12),
                    font(13.0).color(&BLACK).pos(centre),
                ));
            }
            let _ = root.draw(&Text::new(
                "workgroup",
                (left + cw * nx / 2, top + ch * ny + 32),
                font(13.0).color(&BLACK).pos(centre),
            ));
            let _ = root.draw(&Text::new("tile", (8, top - 10), font(13.0).color(&BLACK)));
            for (iy, &tile) in self.tiles.iter().enumerate() {
                let y = top + ch * iy as i32 + ch / 2;
                let _ = root.draw(&Text::new(
                    pair(tile),
                    (left - 8, y),
                    font(13.0)
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Right, VPos::Center)),
                ));
                for (ix, &workgroup) in self.workgroups.iter().enumerate() {
                    let (x0, y0) = (left + cw * ix as i32, top + ch * iy as i32);
                    let Some(e) = self.entry(Configuration { workgroup, tile }) else {
                        continue;
                    };
                    let rel = (best_ns / self.ranked_ns(e)).clamp(0.0, 1.0);
                    let c = ViridisRGB.get_color(rel as f32);
                    let _ = root.draw(&Rectangle::new(
                        [(x0 + 1, y0 + 1), (x0 + cw - 1, y0 + ch - 1)],
                        c.filled(),
                    ));
                    let ink = if rel > 0.55 { BLACK } else { WHITE };
                    let _ = root.draw(&Text::new(
                        format!("{:.2} ms", ms(self.ranked_ns(e))),
                        (x0 + cw / 2, y0 + ch / 2 - 9),
                        font(13.0).color(&ink).pos(centre),
                    ));
                    let _ = root.draw(&Text::new(
                        format!("{:.2}×", e.speedup),
                        (x0 + cw / 2, y0 + ch / 2 + 10),
                        font(12.0).color(&ink).pos(centre),
                    ));
                    let frame = if e.config == self.best().config {
                        Some(RED)
                    } else if e.is_default {
                        Some(WHITE)
                    } else {
                        None
                    };
                    if let Some(col) = frame {
                        for k in 1..4 {
                            let _ = root.draw(&Rectangle::new(
                                [(x0 + k, y0 + k), (x0 + cw - k, y0 + ch - k)],
                                col.stroke_width(1),
                            ));
                        }
                    }
                }
            }
            let _ = root.present();
        }
        RgbImage::from_raw(width, height, buf).expect("the buffer has width × height × 3 bytes")
    }

    /// Writes `<prefix>.csv`, `<prefix>.json` and `<prefix>.png` (each atomically).
    pub fn write(&self, prefix: &Path) -> Result<Written> {
        let with = |ext: &str| {
            let mut name = prefix.as_os_str().to_owned();
            name.push(".");
            name.push(ext);
            PathBuf::from(name)
        };
        let written = Written {
            csv: with("csv"),
            json: with("json"),
            png: with("png"),
        };
        let text = |path: &Path, body: String| {
            crate::output::write_file_atomic(path, body.as_bytes()).map_err(|e| {
                ProfileError::Write {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }
            })
        };
        text(&written.csv, self.to_csv())?;
        text(&written.json, self.to_json())?;
        let img = self.heat_map();
        crate::output::write_atomic(&written.png, |tmp| img.save(tmp).map_err(|e| e.to_string()))
            .map_err(|e| ProfileError::Write {
            path: written.png.clone(),
            message: e.to_string(),
        })?;
        Ok(written)
    }

    /// The tuning cache entry of the best configuration.
    pub fn tuning_entry(&self) -> TuningEntry {
        let best = self.best();
        TuningEntry {
            speedup: best.speedup,
            ranked_by: self.rank_by.to_string(),
            ..TuningEntry::new(
                self.key.clone(),
                &self.device.name,
                best.config.workgroup,
                best.config.tile,
                [self.width, self.height],
            )
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_tiles_run_from_64_to_the_whole_image() {
        assert_eq!(
            default_tiles(1024, 768),
            vec![[64, 64], [128, 128], [256, 256], [512, 512], [1024, 768]]
        );
        assert_eq!(default_tiles(41, 29), vec![[41, 29]]);
        assert_eq!(default_tiles(128, 128), vec![[64, 64], [128, 128]]);
    }

    #[test]
    fn stats_are_median_min_max() {
        let s = Stats::of(&[3.0, 1.0, 2.0]);
        assert_eq!((s.median_ns, s.min_ns, s.max_ns), (2.0, 1.0, 3.0));
        assert_eq!(Stats::of(&[4.0, 1.0, 2.0, 3.0]).median_ns, 2.5);
        assert_eq!(s.samples_ns, vec![3.0, 1.0, 2.0]);
    }

    fn entry(wg: [u32; 2], tiles: usize, wall_ms: f64) -> Entry {
        let wall = Stats::of(&[wall_ms * 1e6]);
        Entry {
            config: Configuration {
                workgroup: wg,
                tile: [tiles as u32, 1],
            },
            tiles,
            batches: 1,
            on_grid: true,
            is_default: false,
            gpu: None,
            kernel: None,
            wall_rays_per_s: 1.0,
            wall,
            gpu_rays_per_s: None,
            host_overhead_per_dispatch_ns: None,
            gpu_gap_per_dispatch_ns: None,
            speedup: 1.0,
            speedup_wall: 1.0,
            differing_pixels: 0,
            loop_limited_pixels: 0,
        }
    }

    #[test]
    fn overhead_fit_is_the_median_of_per_workgroup_slopes() {
        // Two workgroups, 10 ms and 20 ms base, 0.05 ms (50 µs) per dispatch.
        let mut es = Vec::new();
        for (wg, base) in [([8, 8], 10.0), ([16, 16], 20.0)] {
            for tiles in [1, 4, 12, 48] {
                es.push(entry(wg, tiles, base + 0.05 * tiles as f64));
            }
        }
        // A third workgroup with a wild slope does not move the median.
        for tiles in [1, 4, 12, 48] {
            es.push(entry([1, 1], tiles, 100.0 + 3.0 * tiles as f64));
        }
        let f = overhead_fit(&es, |e| Some(e.wall.median_ns)).unwrap();
        assert!((f.ns_per_dispatch - 50_000.0).abs() < 1e-6, "{f:?}");
        assert_eq!(f.per_workgroup.len(), 3);
        let s = &f.per_workgroup[1];
        assert_eq!((s.workgroup, s.points), ([8, 8], 4));
        assert!((s.intercept_ns - 10e6).abs() < 1e-3 && (s.r_squared - 1.0).abs() < 1e-9);
        // One tile count per workgroup: no slope to fit.
        assert!(overhead_fit(&es[..1], |e| Some(e.wall.median_ns)).is_none());
    }

    #[test]
    fn differing_records_compares_bits() {
        let a = vec![PixelRecord::default(); 4];
        let mut b = a.clone();
        assert_eq!(differing_records(&a, &b), 0);
        b[1].rgba[0] = -0.0;
        b[3].steps = 1;
        assert_eq!(differing_records(&a, &b), 2);
        assert_eq!(differing_records(&a, &b[..2]), 4);
    }
}
