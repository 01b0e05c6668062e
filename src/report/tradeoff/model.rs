//! The tradeoff study's data: its errors, options, reference settings, metrics and results.

use std::path::PathBuf;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::frame::diff::DiffError;
use crate::frame::output::OutputError;
use crate::render::{RenderError, VulkanSettings};
use crate::scene::{NormalMethod, Scene, SceneError};

use super::*;

/// Errors of the tradeoff report.
#[derive(Debug, thiserror::Error)]
pub enum TradeoffError {
    /// A sweep value or option is out of range.
    #[error("{parameter}: {message}")]
    InvalidSweep {
        /// The parameter (as the command line names it).
        parameter: String,
        /// What is wrong.
        message: String,
    },
    /// A configuration makes the scene invalid.
    #[error("configuration '{label}': {source}")]
    InvalidConfig {
        /// The configuration.
        label: String,
        /// Why the configured scene is invalid.
        #[source]
        source: Box<SceneError>,
    },
    /// A configuration failed to render.
    #[error("rendering configuration '{label}': {source}")]
    Render {
        /// The configuration.
        label: String,
        /// The render error.
        #[source]
        source: Box<RenderError>,
    },
    /// The device cannot time dispatches.
    #[error("device '{device}' has no timestamp queries; tradeoff measures GPU time with them")]
    NoTimestamps {
        /// The device name.
        device: String,
    },
    /// The reference cache could not be written.
    #[error("reference cache {path}: {message}")]
    Cache {
        /// The cache file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// A plot could not be drawn or written.
    #[error("plot {path}: {message}")]
    Plot {
        /// The plot file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// No configuration of a budget study is within the error budget.
    #[error(
        "no configuration meets --max-error {max_error:e} ({metric}): the best error the study \
         reached is {best:.4e} ({best_label}); raise --max-error to at least that"
    )]
    Unreachable {
        /// The metric.
        metric: String,
        /// The budget asked for.
        max_error: f64,
        /// The smallest error of the study.
        best: f64,
        /// The configuration that reached it.
        best_label: String,
    },
    /// A maximum asked of a study that judged only a sample of the pixels: no sample bounds
    /// the largest error of every pixel.
    #[error(
        "--metric max-abs bounds the largest error of every pixel, and no sample bounds a \
         maximum: this study judged {samples} of the {total} pixels; study every pixel \
         (--samples {total}, the default for max-abs) or use --metric rmse, wrong or holes"
    )]
    SampledMaximum {
        /// The pixels the study judged.
        samples: usize,
        /// The pixels of the image.
        total: usize,
    },
    /// A frame comparison failed.
    #[error(transparent)]
    Diff(#[from] DiffError),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Result of the tradeoff report.
pub type Result<T, E = TradeoffError> = std::result::Result<T, E>;

pub(super) fn invalid(parameter: &str, message: impl Into<String>) -> TradeoffError {
    TradeoffError::InvalidSweep {
        parameter: parameter.into(),
        message: message.into(),
    }
}

/// The name of a normal method, as the command line and the reports spell it.
pub fn normals_name(n: NormalMethod) -> &'static str {
    match n {
        NormalMethod::Central => "central",
        NormalMethod::Tetrahedron => "tetrahedron",
    }
}

pub(super) fn serialize_normals<S: Serializer>(
    n: &NormalMethod,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(normals_name(*n))
}

pub(super) fn deserialize_normals<'de, D: Deserializer<'de>>(
    d: D,
) -> std::result::Result<NormalMethod, D::Error> {
    match String::deserialize(d)?.as_str() {
        "central" => Ok(NormalMethod::Central),
        "tetrahedron" => Ok(NormalMethod::Tetrahedron),
        o => Err(serde::de::Error::custom(format!(
            "unknown normal method '{o}' (expected central or tetrahedron)"
        ))),
    }
}

/// How the reference is marched: the scene's settings with these replaced, Lipschitz division
/// on and relaxation off, rendered on the CPU in f64.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReferenceSettings {
    /// Maximum steps.
    pub max_steps: u32,
    /// Relative hit epsilon.
    pub hit_epsilon: f64,
    /// Smallest hit epsilon.
    pub hit_epsilon_floor: f64,
}

impl Default for ReferenceSettings {
    /// 16384 steps, relative epsilon 1e-6, floor 1e-7 (converged for the seed scene and a
    /// strongly twisted column over a grazing floor; see `tests/tradeoff.rs`).
    fn default() -> Self {
        ReferenceSettings {
            max_steps: 16384,
            hit_epsilon: 1e-6,
            hit_epsilon_floor: 1e-7,
        }
    }
}

/// Version of the reference cache file layout and of the reference's definition; bumping it
/// invalidates every cached reference.
pub(super) const REFERENCE_VERSION: u32 = 1;

impl ReferenceSettings {
    /// Checks the values, naming the parameter of a bad one.
    pub fn validate(&self) -> Result<()> {
        if self.max_steps == 0 || self.max_steps > 1_000_000 {
            return Err(invalid(
                "--reference-steps",
                format!("{}: must be in 1..=1000000", self.max_steps),
            ));
        }
        if !(self.hit_epsilon.is_finite() && self.hit_epsilon >= 0.0) {
            return Err(invalid(
                "--reference-epsilon",
                format!("{}: must be finite and ≥ 0", self.hit_epsilon),
            ));
        }
        if !(self.hit_epsilon_floor.is_finite() && self.hit_epsilon_floor > 0.0) {
            return Err(invalid(
                "reference hit_epsilon_floor",
                format!("{}: must be finite and > 0", self.hit_epsilon_floor),
            ));
        }
        Ok(())
    }

    /// The scene as the reference marches it.
    pub fn scene(&self, scene: &Scene) -> Scene {
        let mut out = scene.clone();
        let s = &mut out.settings;
        s.max_steps = self.max_steps;
        s.hit_epsilon = self.hit_epsilon;
        s.hit_epsilon_floor = self.hit_epsilon_floor;
        s.lipschitz = true;
        s.relaxation = 1.0;
        out
    }

    /// The cache key of the reference of a scene at a size: scene content hash, size, these
    /// settings and the reference version.
    pub fn cache_key(&self, scene: &Scene, width: u32, height: u32) -> String {
        format!(
            "v{REFERENCE_VERSION}-{:016x}-{width}x{height}-s{}-e{:e}-f{:e}",
            scene.content_hash(),
            self.max_steps,
            self.hit_epsilon,
            self.hit_epsilon_floor
        )
    }
}

/// Where a reference came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ReferenceSource {
    /// Rendered now, in this many seconds; written to the cache file when there is one.
    Computed {
        /// CPU render time.
        seconds: f64,
        /// The cache file written.
        cached_to: Option<PathBuf>,
    },
    /// Read from this cache file.
    Cached(PathBuf),
}

/// The errors of a frame against the reference.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Errors {
    /// Root mean square linear RGB difference over all pixels and channels.
    pub rmse: f64,
    /// Largest absolute linear RGB difference.
    pub max_abs: f32,
    /// Wrong pixels: hit/miss state or material differs from the reference, or a linear RGB
    /// channel differs by more than the tolerance.
    #[serde(rename = "wrong_pixels")]
    pub wrong: usize,
    /// Wrong pixels in percent of the image.
    pub wrong_percent: f64,
    /// Hole pixels: the reference hit a surface, the configuration did not (missed or ran out
    /// of steps).
    #[serde(rename = "hole_pixels")]
    pub holes: usize,
    /// Hole pixels in percent of the image.
    pub hole_percent: f64,
    /// Mean marching steps per pixel.
    pub mean_steps: f64,
    /// Pixels whose ray ran out of steps.
    pub out_of_steps: usize,
    /// The error split into geometry and shading, boundary pixels and the rest.
    pub split: ErrorSplit,
}

/// Which error the Pareto front and the plot use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Metric {
    /// [`Errors::rmse`].
    #[default]
    Rmse,
    /// [`Errors::max_abs`].
    MaxAbs,
    /// [`Errors::wrong_percent`].
    Wrong,
    /// [`Errors::hole_percent`].
    Holes,
}

impl Metric {
    /// Every metric.
    pub const ALL: [Metric; 4] = [Metric::Rmse, Metric::MaxAbs, Metric::Wrong, Metric::Holes];

    /// The metric's value.
    pub fn of(self, e: &Errors) -> f64 {
        match self {
            Metric::Rmse => e.rmse,
            Metric::MaxAbs => f64::from(e.max_abs),
            Metric::Wrong => e.wrong_percent,
            Metric::Holes => e.hole_percent,
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Metric::Rmse => "rmse",
            Metric::MaxAbs => "max-abs",
            Metric::Wrong => "wrong",
            Metric::Holes => "holes",
        }
    }

    /// The axis title of the plot.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Rmse => "RMSE against the reference (linear RGB)",
            Metric::MaxAbs => "max abs error against the reference (linear RGB)",
            Metric::Wrong => "wrong pixels (%)",
            Metric::Holes => "hole pixels (%)",
        }
    }
}

impl std::str::FromStr for Metric {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        Metric::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| format!("unknown metric '{s}' (expected rmse, max-abs, wrong or holes)"))
    }
}

/// How to run a tradeoff study.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Timed renders per configuration (after one untimed render that compiles the kernel and
    /// gives the frame that is compared).
    pub repeats: usize,
    /// Wrong-pixel tolerance (max abs linear RGB).
    pub tolerance: f32,
    /// The error of the Pareto front and the plot.
    pub metric: Metric,
    /// What the configurations are measured against (the oracle by default).
    pub against: Reference,
    /// How the converged reference is marched (for [`Reference::Converged`]).
    pub reference: ReferenceSettings,
    /// Reference cache folder (`None`: no cache).
    pub cache_dir: Option<PathBuf>,
    /// Dispatch settings (precision and variant are set per configuration). The default tile
    /// covers images up to 1024×1024 in one dispatch.
    pub dispatch: VulkanSettings,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            width: 320,
            height: 240,
            repeats: 5,
            tolerance: 0.01,
            metric: Metric::Rmse,
            against: Reference::Oracle,
            reference: ReferenceSettings::default(),
            cache_dir: cache_dir(),
            dispatch: VulkanSettings {
                tile: [1024, 1024],
                ..VulkanSettings::default()
            },
        }
    }
}

impl Options {
    /// Checks the options, naming the parameter of a bad one.
    pub fn validate(&self) -> Result<()> {
        if self.width == 0 || self.height == 0 {
            return Err(invalid("--size", "width and height must be at least 1"));
        }
        if self.repeats == 0 {
            return Err(invalid("--repeats", "must be at least 1"));
        }
        if !(self.tolerance.is_finite() && self.tolerance >= 0.0) {
            return Err(invalid(
                "--tolerance",
                format!("{}: must be finite and ≥ 0", self.tolerance),
            ));
        }
        self.reference.validate()
    }
}

/// The reference of a study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ReferenceInfo {
    /// What it is.
    pub kind: Reference,
    /// How it was marched (the converged reference).
    pub settings: ReferenceSettings,
    /// Its cache key.
    pub key: String,
    /// Where it came from.
    pub source: ReferenceSource,
    /// Pixels that hit a surface.
    pub hits: usize,
    /// Pixels whose ray ran out of steps (0 for a converged reference: more steps would then
    /// change nothing; 0 for the oracle).
    pub out_of_steps: usize,
    /// Mean steps per pixel (0 for the oracle, which samples instead of stepping).
    pub mean_steps: f64,
    /// Pixels next to a silhouette, material edge or checker boundary of the reference
    /// ([`boundary_mask`]).
    pub boundary_pixels: usize,
}

/// One measured configuration.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Point {
    /// The settings.
    pub config: Config,
    /// What differs from the baseline.
    pub label: String,
    /// True for the baseline (the scene's own settings, f32, specialised).
    pub baseline: bool,
    /// Median GPU time in milliseconds (timestamp queries, sum over tiles); JSON `gpu_s`.
    #[serde(
        rename = "gpu_s",
        serialize_with = "crate::report::common::schema::ms_as_s"
    )]
    pub gpu_ms: f64,
    /// Every timed repeat, in milliseconds, in the order run; JSON `gpu_s_runs`.
    #[serde(
        rename = "gpu_s_runs",
        serialize_with = "crate::report::common::schema::ms_vec_as_s"
    )]
    pub gpu_ms_runs: Vec<f64>,
    /// The errors against the reference.
    pub errors: Errors,
    /// On the Pareto front of (GPU time, metric).
    pub pareto: bool,
}

/// The result of a tradeoff study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Tradeoff {
    /// The scene's name (file or "built-in seed scene").
    pub scene: String,
    /// The scene's content hash (hex).
    pub scene_hash: String,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The device.
    #[serde(serialize_with = "crate::report::common::schema::device_info")]
    pub device: crate::render::DeviceInfo,
    /// The GPU time used: `tile_timestamp_sum` (`Timing::gpu_sum_ns`, the sum of the tiles'
    /// timestamp intervals).
    pub timer: String,
    /// Timed repeats per configuration.
    pub repeats: usize,
    /// Wrong-pixel tolerance.
    pub tolerance: f32,
    /// The error of the Pareto front.
    pub metric: Metric,
    /// The reference.
    pub reference: ReferenceInfo,
    /// The sweep.
    pub sweep: Sweep,
    /// Things the study skipped or the reader should know.
    pub notes: Vec<String>,
    /// The configurations, fastest first.
    pub points: Vec<Point>,
}

/// A stage of [`run()`], for progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Rendering the reference on the CPU: rows done, rows in all.
    Reference(usize, usize),
    /// Compiling and rendering each configuration once: done, total.
    Compile(usize, usize),
    /// Timed repeats: renders done, renders in all.
    Timing(usize, usize),
}
