//! The profile's data: the sweep spec, configurations, samples, statistics and the report.

use std::path::PathBuf;

use serde::Serialize;

use crate::precision::Precision;
use crate::render::tuning::TuningKey;
use crate::render::{
    Context, DeviceInfo, DispatchConfig, FrameRender, GpuError, RenderError, Variant,
    VulkanSettings,
};

use super::*;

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

    pub(super) fn dispatch(&self, tile: [u32; 2], flags: u32) -> DispatchConfig {
        DispatchConfig {
            tile,
            tiles_per_batch: self.tiles_per_batch,
            in_flight: self.in_flight,
            flags,
        }
    }
}

/// One render of the sweep, as it finishes.
#[derive(Debug)]
pub struct Observation<'a> {
    /// The configuration rendered.
    pub config: Configuration,
    /// Whether it was a timed render (else a warm-up).
    pub timed: bool,
    /// The render: its frame (colour, steps and outcome: the colour record the sweep times),
    /// its tile plan and times.
    pub render: &'a FrameRender,
    /// Renders finished so far (this one included).
    pub done: usize,
    /// Renders in the sweep.
    pub total: usize,
}

/// Median, min and max of a time over the repeats, in nanoseconds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Stats {
    /// Median (the mean of the two middle samples for an even count).
    #[serde(
        rename = "median_s",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
    pub median_ns: f64,
    /// Smallest sample.
    #[serde(
        rename = "min_s",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
    pub min_ns: f64,
    /// Largest sample.
    #[serde(
        rename = "max_s",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
    pub max_ns: f64,
    /// Every sample, in repeat order.
    #[serde(
        rename = "samples_s",
        serialize_with = "crate::report::common::schema::ns_vec_as_s"
    )]
    pub samples_ns: Vec<f64>,
}

impl Stats {
    /// Statistics of at least one sample.
    pub fn of(samples: &[f64]) -> Stats {
        assert!(!samples.is_empty(), "statistics of no samples");
        let (min, max) = samples
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            });
        Stats {
            median_ns: crate::report::common::stats::median(samples),
            min_ns: min,
            max_ns: max,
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
    #[serde(
        rename = "host_overhead_per_dispatch_s",
        serialize_with = "crate::report::common::schema::opt_ns_as_s"
    )]
    pub host_overhead_per_dispatch_ns: Option<f64>,
    /// max(0, median GPU time − median kernel time) / dispatches: how long the device sat idle
    /// between dispatches, per dispatch (0 where dispatches overlap on the device).
    #[serde(
        rename = "gpu_gap_per_dispatch_s",
        serialize_with = "crate::report::common::schema::opt_ns_as_s"
    )]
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
    #[serde(
        rename = "s_per_dispatch",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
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
    #[serde(
        rename = "s_per_dispatch",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
    pub ns_per_dispatch: f64,
    /// The intercept, nanoseconds (the time the fit gives for zero dispatches).
    #[serde(
        rename = "intercept_s",
        serialize_with = "crate::report::common::schema::ns_as_s"
    )]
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
    #[serde(
        rename = "pipeline_s",
        serialize_with = "crate::report::common::schema::ms_as_s"
    )]
    pub pipeline_ms: f64,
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
    #[serde(serialize_with = "crate::report::common::schema::device_info")]
    pub device: DeviceInfo,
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
    #[serde(
        rename = "compile_s",
        serialize_with = "crate::report::common::schema::ms_as_s"
    )]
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
    #[serde(
        rename = "gpu_idle_per_dispatch_s",
        serialize_with = "crate::report::common::schema::opt_ns_as_s"
    )]
    pub gpu_idle_per_dispatch_ns: Option<f64>,
    /// The host's one-minute load average before and after the sweep (`/proc/loadavg`; `None`
    /// where the system has none): a load above [`Profile::host_cores`] means other processes
    /// competed for the CPU, and on a CPU device (lavapipe) for the "GPU" too.
    pub load_average: Option<[f64; 2]>,
    /// Logical CPU cores of the host.
    pub host_cores: usize,
}

/// The paths [`Profile::write`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Written {
    /// The CSV table.
    pub csv: PathBuf,
    /// The JSON profile.
    pub json: PathBuf,
    /// The heat map; `None` in a build without the feature `plots`.
    pub png: Option<PathBuf>,
}
