//! The `tradeoff` report: the error of the marcher's settings against their GPU run time, for one
//! scene.
//!
//! A [`Sweep`] lists values for each setting ([`SweepAxis`]): max steps, hit epsilon,
//! over-relaxation ω (Keinert et al. 2014, with its fallback), Lipschitz division on or off, the
//! normal method, the AO sample count, the precision and the kernel variant. The axes named in
//! [`Sweep::grid`] are combined as a full product; every other axis is varied one value at a time
//! around the baseline (the scene's own settings, f32, specialised kernel). Each [`Config`] is
//! rendered on a Vulkan device and compared with a **reference**: the CPU f64 render of the same
//! scene with the marching made tight ([`ReferenceSettings`]: many steps, a small hit epsilon,
//! Lipschitz division on, no relaxation; shading as the scene asks). The reference is computed
//! once and cached on disk ([`reference`], [`cache_dir`]), keyed by the scene's content hash, the
//! image size and the reference settings.
//!
//! For each configuration [`run`] measures the GPU time (timestamp queries: the median over
//! repeats of [`crate::gpu::Timing::gpu_sum_ns`], the sum of the tiles' dispatch times; repeats
//! go round-robin over the configurations so slow drift of the machine affects all alike) and
//! the errors against the reference ([`Errors`]): RMSE, max abs, wrong pixels, hole pixels (the
//! reference hit, the configuration did not) and mean steps per pixel. [`pareto_front`] marks the
//! configurations that no other one dominates in (time, error). The [`Tradeoff`] prints as a
//! table and writes CSV, JSON and a log–log plot (PNG and SVG) with the front highlighted.
//!
//! ```
//! use sdfmarch::report::tradeoff::{Config, Sweep, pareto_front};
//! use sdfmarch::scene::Scene;
//!
//! let scene = Scene::seed();
//! let baseline = Config::of_scene(&scene);
//! let sweep = Sweep { max_steps: vec![32, 64, 128], ..Sweep::none() };
//! let configs = sweep.configurations(&baseline);
//! assert_eq!(configs[0], baseline);
//! assert_eq!(configs.len(), 4);
//! // (time, error): the second point is slower and worse than the first.
//! assert_eq!(pareto_front(&[(1.0, 0.1), (2.0, 0.2), (3.0, 0.01)]), vec![true, false, true]);
//! ```

use std::ffi::OsString;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Serialize, Serializer};

use crate::Precision;
use crate::codegen::Variant;
use crate::diff::{self, DiffError};
use crate::frame::{Frame, Outcome};
use crate::output::{self, OutputError};
use crate::render::{RenderError, VulkanRenderer, VulkanSettings};
use crate::scene::{AoSettings, NormalMethod, Scene, SceneError};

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
    /// A frame comparison failed.
    #[error(transparent)]
    Diff(#[from] DiffError),
    /// An output file could not be written.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Result of the tradeoff report.
pub type Result<T, E = TradeoffError> = std::result::Result<T, E>;

fn invalid(parameter: &str, message: impl Into<String>) -> TradeoffError {
    TradeoffError::InvalidSweep {
        parameter: parameter.into(),
        message: message.into(),
    }
}

/// The name of a kernel variant, as the command line and the reports spell it.
pub fn variant_name(v: Variant) -> &'static str {
    match v {
        Variant::Specialised => "specialised",
        Variant::AllFeatures => "all-features",
    }
}

fn serialize_variant<S: Serializer>(v: &Variant, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(variant_name(*v))
}

/// The name of a normal method, as the command line and the reports spell it.
pub fn normals_name(n: NormalMethod) -> &'static str {
    match n {
        NormalMethod::Central => "central",
        NormalMethod::Tetrahedron => "tetrahedron",
    }
}

fn serialize_normals<S: Serializer>(
    n: &NormalMethod,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_str(normals_name(*n))
}

/// One set of marcher settings to measure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Config {
    /// Maximum sphere-tracing steps.
    pub max_steps: u32,
    /// Hit epsilon relative to the distance travelled (the floor stays the scene's).
    pub hit_epsilon: f64,
    /// Over-relaxation ω (1 = plain sphere tracing).
    pub relaxation: f64,
    /// Divide steps by the scene's Lipschitz bound.
    pub lipschitz: bool,
    /// Normal estimate.
    #[serde(serialize_with = "serialize_normals")]
    pub normals: NormalMethod,
    /// Ambient-occlusion samples (0 = AO off; spacing and strength stay the scene's).
    pub ao_samples: u32,
    /// Precision of the kernel.
    pub precision: Precision,
    /// Kernel variant.
    #[serde(rename = "kernel", serialize_with = "serialize_variant")]
    pub variant: Variant,
}

impl Config {
    /// The scene's own settings, in f32 with the specialised kernel: the baseline of a sweep.
    pub fn of_scene(scene: &Scene) -> Config {
        let s = &scene.settings;
        Config {
            max_steps: s.max_steps,
            hit_epsilon: s.hit_epsilon,
            relaxation: s.relaxation,
            lipschitz: s.lipschitz,
            normals: s.normals,
            ao_samples: s.ao.as_ref().map_or(0, |a| a.samples),
            precision: Precision::F32,
            variant: Variant::Specialised,
        }
    }

    /// A clone of the scene with these settings (everything else unchanged). A scene without AO
    /// that is given AO samples uses the default AO spacing and strength.
    pub fn apply(&self, scene: &Scene) -> Scene {
        let mut out = scene.clone();
        let s = &mut out.settings;
        s.max_steps = self.max_steps;
        s.hit_epsilon = self.hit_epsilon;
        s.relaxation = self.relaxation;
        s.lipschitz = self.lipschitz;
        s.normals = self.normals;
        s.ao = if self.ao_samples == 0 {
            None
        } else {
            Some(AoSettings {
                samples: self.ao_samples,
                ..scene.settings.ao.clone().unwrap_or_default()
            })
        };
        out
    }

    /// The render options of this configuration, on top of `base` (workgroup, tiles).
    pub fn vulkan_settings(&self, base: &VulkanSettings) -> VulkanSettings {
        VulkanSettings {
            precision: self.precision,
            variant: self.variant,
            ..*base
        }
    }

    /// A short name: what differs from `baseline` ("baseline" when nothing does).
    pub fn label(&self, baseline: &Config) -> String {
        let mut parts = Vec::new();
        if self.max_steps != baseline.max_steps {
            parts.push(format!("steps {}", self.max_steps));
        }
        if self.hit_epsilon != baseline.hit_epsilon {
            parts.push(format!("eps {:e}", self.hit_epsilon));
        }
        if self.relaxation != baseline.relaxation {
            parts.push(format!("ω {}", self.relaxation));
        }
        if self.lipschitz != baseline.lipschitz {
            parts.push(
                if self.lipschitz {
                    "Lipschitz on"
                } else {
                    "Lipschitz off"
                }
                .into(),
            );
        }
        if self.normals != baseline.normals {
            parts.push(normals_name(self.normals).into());
        }
        if self.ao_samples != baseline.ao_samples {
            parts.push(if self.ao_samples == 0 {
                "no AO".into()
            } else {
                format!("AO {}", self.ao_samples)
            });
        }
        if self.precision != baseline.precision {
            parts.push(self.precision.to_string());
        }
        if self.variant != baseline.variant {
            parts.push(variant_name(self.variant).into());
        }
        if parts.is_empty() {
            "baseline".into()
        } else {
            parts.join(", ")
        }
    }
}

/// One swept setting.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub enum SweepAxis {
    /// [`Config::max_steps`] (`steps`).
    Steps,
    /// [`Config::hit_epsilon`] (`epsilon`).
    Epsilon,
    /// [`Config::relaxation`] (`relaxation`).
    Relaxation,
    /// [`Config::lipschitz`] (`lipschitz`).
    Lipschitz,
    /// [`Config::normals`] (`normals`).
    Normals,
    /// [`Config::ao_samples`] (`ao`).
    Ao,
    /// [`Config::precision`] (`precision`).
    Precision,
    /// [`Config::variant`] (`kernel`).
    Kernel,
}

impl SweepAxis {
    /// Every axis.
    pub const ALL: [SweepAxis; 8] = [
        SweepAxis::Steps,
        SweepAxis::Epsilon,
        SweepAxis::Relaxation,
        SweepAxis::Lipschitz,
        SweepAxis::Normals,
        SweepAxis::Ao,
        SweepAxis::Precision,
        SweepAxis::Kernel,
    ];

    /// The axis name used by `--grid`.
    pub fn name(self) -> &'static str {
        match self {
            SweepAxis::Steps => "steps",
            SweepAxis::Epsilon => "epsilon",
            SweepAxis::Relaxation => "relaxation",
            SweepAxis::Lipschitz => "lipschitz",
            SweepAxis::Normals => "normals",
            SweepAxis::Ao => "ao",
            SweepAxis::Precision => "precision",
            SweepAxis::Kernel => "kernel",
        }
    }
}

impl std::fmt::Display for SweepAxis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for SweepAxis {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        SweepAxis::ALL
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| {
                let names: Vec<&str> = SweepAxis::ALL.iter().map(|a| a.name()).collect();
                format!("unknown axis '{s}' (expected one of {})", names.join(", "))
            })
    }
}

/// The values to sweep per setting. An empty list leaves that setting at the baseline.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sweep {
    /// Max steps.
    pub max_steps: Vec<u32>,
    /// Relative hit epsilons.
    pub hit_epsilon: Vec<f64>,
    /// Over-relaxation factors ω in [1, 2).
    pub relaxation: Vec<f64>,
    /// Lipschitz division on/off.
    pub lipschitz: Vec<bool>,
    /// Normal methods.
    #[serde(skip)]
    pub normals: Vec<NormalMethod>,
    /// AO sample counts (0 = off).
    pub ao_samples: Vec<u32>,
    /// Precisions.
    pub precision: Vec<Precision>,
    /// Kernel variants.
    #[serde(skip)]
    pub variant: Vec<Variant>,
    /// Axes combined as a full product (the others vary one at a time around the baseline).
    pub grid: Vec<SweepAxis>,
}

impl Default for Sweep {
    /// The default sweep: max steps × hit epsilon as a grid, everything else one at a time.
    fn default() -> Self {
        Sweep {
            max_steps: vec![16, 32, 64, 128, 256, 512, 1024],
            hit_epsilon: vec![5e-3, 1e-3, 5e-4, 1e-4, 2e-5],
            relaxation: vec![1.0, 1.2, 1.5, 1.8],
            lipschitz: vec![true, false],
            normals: vec![NormalMethod::Central, NormalMethod::Tetrahedron],
            ao_samples: vec![0, 1, 3, 5, 8],
            precision: vec![Precision::F32, Precision::F64],
            variant: vec![Variant::Specialised, Variant::AllFeatures],
            grid: vec![SweepAxis::Steps, SweepAxis::Epsilon],
        }
    }
}

impl Sweep {
    /// A sweep of nothing: only the baseline. Fill in the axes to vary.
    pub fn none() -> Sweep {
        Sweep {
            max_steps: Vec::new(),
            hit_epsilon: Vec::new(),
            relaxation: Vec::new(),
            lipschitz: Vec::new(),
            normals: Vec::new(),
            ao_samples: Vec::new(),
            precision: Vec::new(),
            variant: Vec::new(),
            grid: Vec::new(),
        }
    }

    /// Checks every value's range, naming the parameter of a bad one.
    pub fn validate(&self) -> Result<()> {
        for &s in &self.max_steps {
            if s == 0 || s > 1_000_000 {
                return Err(invalid(
                    "--steps",
                    format!("{s}: max steps must be in 1..=1000000"),
                ));
            }
        }
        for &e in &self.hit_epsilon {
            if !(e.is_finite() && e >= 0.0) {
                return Err(invalid(
                    "--epsilon",
                    format!("{e}: the hit epsilon must be finite and ≥ 0"),
                ));
            }
        }
        for &w in &self.relaxation {
            if !(1.0..2.0).contains(&w) {
                return Err(invalid("--relaxation", format!("{w}: ω must be in [1, 2)")));
            }
        }
        for &a in &self.ao_samples {
            if a > 64 {
                return Err(invalid(
                    "--ao",
                    format!("{a}: at most 64 AO samples (0 = off)"),
                ));
            }
        }
        Ok(())
    }

    /// The configurations to measure, the baseline first, without duplicates: the full product of
    /// the [`Sweep::grid`] axes (other settings at the baseline), then each other axis one value
    /// at a time.
    pub fn configurations(&self, baseline: &Config) -> Vec<Config> {
        let mut out = vec![baseline.clone()];
        let mut grid = vec![baseline.clone()];
        for axis in SweepAxis::ALL {
            if self.grid.contains(&axis) {
                grid = grid.iter().flat_map(|c| self.along(axis, c)).collect();
            }
        }
        push_new(&mut out, grid);
        for axis in SweepAxis::ALL {
            if !self.grid.contains(&axis) {
                push_new(&mut out, self.along(axis, baseline));
            }
        }
        out
    }

    /// `c` with `axis` set to each of its values (just `c` for an empty axis).
    fn along(&self, axis: SweepAxis, c: &Config) -> Vec<Config> {
        fn each<T: Copy>(vals: &[T], c: &Config, set: impl Fn(&mut Config, T)) -> Vec<Config> {
            if vals.is_empty() {
                return vec![c.clone()];
            }
            vals.iter()
                .map(|&v| {
                    let mut n = c.clone();
                    set(&mut n, v);
                    n
                })
                .collect()
        }
        match axis {
            SweepAxis::Steps => each(&self.max_steps, c, |n, v| n.max_steps = v),
            SweepAxis::Epsilon => each(&self.hit_epsilon, c, |n, v| n.hit_epsilon = v),
            SweepAxis::Relaxation => each(&self.relaxation, c, |n, v| n.relaxation = v),
            SweepAxis::Lipschitz => each(&self.lipschitz, c, |n, v| n.lipschitz = v),
            SweepAxis::Normals => each(&self.normals, c, |n, v| n.normals = v),
            SweepAxis::Ao => each(&self.ao_samples, c, |n, v| n.ao_samples = v),
            SweepAxis::Precision => each(&self.precision, c, |n, v| n.precision = v),
            SweepAxis::Kernel => each(&self.variant, c, |n, v| n.variant = v),
        }
    }
}

fn push_new(out: &mut Vec<Config>, items: Vec<Config>) {
    for c in items {
        if !out.contains(&c) {
            out.push(c);
        }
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
const REFERENCE_VERSION: u32 = 1;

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

/// The cache folder: `$SDFMARCH_CACHE_DIR` when set, else `$XDG_CACHE_HOME/sdfmarch`, else
/// `~/.cache/sdfmarch`; `None` when none of these can be formed.
pub fn cache_dir() -> Option<PathBuf> {
    crate::tuning::cache_dir().ok()
}

/// [`cache_dir`] with the environment given as a lookup (for tests): the rules of
/// [`crate::tuning::cache_dir_from`].
pub fn cache_dir_from(env: impl Fn(&str) -> Option<OsString>) -> Option<PathBuf> {
    crate::tuning::cache_dir_from(
        env(crate::tuning::CACHE_DIR_ENV),
        env("XDG_CACHE_HOME"),
        env("HOME"),
    )
    .ok()
}

/// The file of a cached reference in a cache folder.
pub fn reference_cache_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("tradeoff-reference-{key}.bin"))
}

/// Where a reference came from.
#[derive(Debug, Clone, PartialEq, Serialize)]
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

/// Renders the reference (CPU, f64) without the cache.
pub fn render_reference(
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &ReferenceSettings,
    progress: &(dyn Fn(u32) + Sync),
) -> Frame {
    crate::cpu::render(
        &settings.scene(scene),
        width,
        height,
        Precision::F64,
        progress,
    )
}

/// The reference of a scene at a size: read from `cache_dir` when cached there, else rendered
/// ([`render_reference`]) and written there. A missing, unreadable or mismatched cache file is
/// recomputed and overwritten.
pub fn reference(
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &ReferenceSettings,
    cache_dir: Option<&Path>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(Frame, ReferenceSource)> {
    settings.validate()?;
    let key = settings.cache_key(scene, width, height);
    let path = cache_dir.map(|d| reference_cache_path(d, &key));
    if let Some(p) = &path
        && let Ok(bytes) = std::fs::read(p)
        && let Some(frame) = decode_frame(&bytes, &key)
        && frame.width == width
        && frame.height == height
    {
        return Ok((frame, ReferenceSource::Cached(p.clone())));
    }
    let start = Instant::now();
    let frame = render_reference(scene, width, height, settings, progress);
    let seconds = start.elapsed().as_secs_f64();
    if let Some(p) = &path {
        let dir = p.parent().unwrap_or(Path::new("."));
        std::fs::create_dir_all(dir).map_err(|e| TradeoffError::Cache {
            path: p.clone(),
            message: format!("cannot create {}: {e}", dir.display()),
        })?;
        let bytes = encode_frame(&frame, &key);
        output::write_file_atomic(p, &bytes).map_err(|e| TradeoffError::Cache {
            path: p.clone(),
            message: e.to_string(),
        })?;
    }
    Ok((
        frame,
        ReferenceSource::Computed {
            seconds,
            cached_to: path,
        },
    ))
}

const MAGIC: &[u8; 8] = b"SDFREF\0\x01";

/// A frame as bytes (little-endian): magic, key length and key, width, height, then per pixel
/// RGBA, depth, steps, material and outcome.
fn encode_frame(f: &Frame, key: &str) -> Vec<u8> {
    let mut b = Vec::with_capacity(24 + key.len() + f.len() * 29);
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&(key.len() as u32).to_le_bytes());
    b.extend_from_slice(key.as_bytes());
    b.extend_from_slice(&f.width.to_le_bytes());
    b.extend_from_slice(&f.height.to_le_bytes());
    for i in 0..f.len() {
        for c in f.color[i] {
            b.extend_from_slice(&c.to_le_bytes());
        }
        b.extend_from_slice(&f.depth[i].to_le_bytes());
        b.extend_from_slice(&f.steps[i].to_le_bytes());
        b.extend_from_slice(&f.material[i].to_le_bytes());
        b.push(f.outcome[i] as u8);
    }
    b
}

/// The frame of [`encode_frame`] bytes, `None` unless the bytes are complete and carry `key`.
fn decode_frame(b: &[u8], key: &str) -> Option<Frame> {
    struct Reader<'a>(&'a [u8]);
    impl Reader<'_> {
        fn take(&mut self, n: usize) -> Option<&[u8]> {
            if self.0.len() < n {
                return None;
            }
            let (h, t) = self.0.split_at(n);
            self.0 = t;
            Some(h)
        }
        fn u32(&mut self) -> Option<u32> {
            Some(u32::from_le_bytes(self.take(4)?.try_into().ok()?))
        }
        fn f32(&mut self) -> Option<f32> {
            Some(f32::from_le_bytes(self.take(4)?.try_into().ok()?))
        }
    }
    let mut r = Reader(b);
    if r.take(8)? != MAGIC {
        return None;
    }
    let klen = r.u32()? as usize;
    if r.take(klen)? != key.as_bytes() {
        return None;
    }
    let (w, h) = (r.u32()?, r.u32()?);
    let n = (w as usize).checked_mul(h as usize)?;
    if r.0.len() != n.checked_mul(29)? {
        return None;
    }
    let mut f = Frame::new(w, h);
    for i in 0..n {
        f.color[i] = [r.f32()?, r.f32()?, r.f32()?, r.f32()?];
        f.depth[i] = r.f32()?;
        f.steps[i] = r.u32()?;
        f.material[i] = r.u32()?;
        f.outcome[i] = Outcome::from_code(u32::from(r.take(1)?[0]))?;
    }
    Some(f)
}

/// The errors of a frame against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Errors {
    /// Root mean square linear RGB difference over all pixels and channels.
    pub rmse: f64,
    /// Largest absolute linear RGB difference.
    pub max_abs: f32,
    /// Wrong pixels: hit/miss state or material differs from the reference, or a linear RGB
    /// channel differs by more than the tolerance.
    pub wrong: usize,
    /// Wrong pixels in percent of the image.
    pub wrong_percent: f64,
    /// Hole pixels: the reference hit a surface, the configuration did not (missed or ran out
    /// of steps).
    pub holes: usize,
    /// Hole pixels in percent of the image.
    pub hole_percent: f64,
    /// Mean marching steps per pixel.
    pub mean_steps: f64,
    /// Pixels whose ray ran out of steps.
    pub out_of_steps: usize,
}

/// Compares a frame with the reference; `tolerance` is the wrong-pixel threshold on the max abs
/// linear RGB difference.
pub fn errors(reference: &Frame, frame: &Frame, tolerance: f32) -> Result<Errors> {
    let d = diff::diff(reference, frame, tolerance)?;
    let holes = (0..reference.len())
        .filter(|&i| reference.is_hit(i) && !frame.is_hit(i))
        .count();
    let wrong = d.flips + d.interior_differ;
    Ok(Errors {
        rmse: d.rmse,
        max_abs: d.max_abs,
        wrong,
        wrong_percent: d.percent(wrong),
        holes,
        hole_percent: d.percent(holes),
        mean_steps: frame.mean_steps(),
        out_of_steps: frame.outcome_counts()[Outcome::MaxSteps as usize],
    })
}

/// Which error the Pareto front and the plot use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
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

/// True when `a` dominates `b` in (time, error): at least as fast and at least as accurate, and
/// strictly better in one of the two.
pub fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
}

/// The Pareto front of (time, error) points: `true` for each point that no other point
/// dominates ([`dominates`]). Equal points are both on the front or both off it.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&p| !points.iter().any(|&q| dominates(q, p)))
        .collect()
}

/// The median of a non-empty list (mean of the two middle values for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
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
    /// How the reference is marched.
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
    /// How it was marched.
    pub settings: ReferenceSettings,
    /// Its cache key.
    pub key: String,
    /// Where it came from.
    pub source: ReferenceSource,
    /// Pixels that hit a surface.
    pub hits: usize,
    /// Pixels whose ray ran out of steps (0 for a converged reference: more steps would then
    /// change nothing).
    pub out_of_steps: usize,
    /// Mean steps per pixel.
    pub mean_steps: f64,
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
    /// Median GPU time in milliseconds (timestamp queries, sum over tiles).
    pub gpu_ms: f64,
    /// Every timed repeat, in milliseconds, in the order run.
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
    /// Device name.
    pub device: String,
    /// Driver name and info.
    pub driver: String,
    /// The GPU time used: `Timing::gpu_sum_ns` (the sum of the tiles' timestamp intervals).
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

/// A stage of [`run`], for progress display.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    /// Rendering the reference on the CPU: rows done, rows in all.
    Reference(usize, usize),
    /// Compiling and rendering each configuration once: done, total.
    Compile(usize, usize),
    /// Timed repeats: renders done, renders in all.
    Timing(usize, usize),
}

/// Runs a study: the reference (cached), then every configuration of the sweep on the renderer's
/// device. `name` names the scene in the report.
pub fn run(
    renderer: &VulkanRenderer,
    scene: &Scene,
    name: &str,
    sweep: &Sweep,
    options: &Options,
    progress: &(dyn Fn(Stage) + Sync),
) -> Result<Tradeoff> {
    sweep.validate()?;
    options.validate()?;
    let info = renderer.context().info().clone();
    let baseline = Config::of_scene(scene);
    let mut notes = Vec::new();
    let mut configs = sweep.configurations(&baseline);
    if !info.shader_float64 && configs.iter().any(|c| c.precision == Precision::F64) {
        configs.retain(|c| c.precision != Precision::F64);
        notes.push(format!(
            "f64 configurations skipped: '{}' lacks shaderFloat64",
            info.name
        ));
    }
    let scenes: Vec<Scene> = configs
        .iter()
        .map(|c| {
            let s = c.apply(scene);
            s.validate()
                .map_err(|source| TradeoffError::InvalidConfig {
                    label: c.label(&baseline),
                    source: Box::new(source),
                })?;
            Ok(s)
        })
        .collect::<Result<_>>()?;

    let (w, h) = (options.width, options.height);
    let (reference, source) = reference(
        scene,
        w,
        h,
        &options.reference,
        options.cache_dir.as_deref(),
        &|r| progress(Stage::Reference(r as usize, h as usize)),
    )?;
    let ref_out = reference.outcome_counts()[Outcome::MaxSteps as usize];
    if ref_out > 0 {
        notes.push(format!(
            "the reference ran out of steps at {ref_out} pixels: raise --reference-steps"
        ));
    }
    let ref_info = ReferenceInfo {
        settings: options.reference.clone(),
        key: options.reference.cache_key(scene, w, h),
        source,
        hits: reference.outcome_counts()[Outcome::Hit as usize],
        out_of_steps: ref_out,
        mean_steps: reference.mean_steps(),
    };

    let render = |i: usize| -> Result<(Frame, f64)> {
        let c = &configs[i];
        let settings = c.vulkan_settings(&options.dispatch);
        let r = renderer
            .render(&scenes[i], w, h, &settings, &mut |_, _| {})
            .map_err(|source| TradeoffError::Render {
                label: c.label(&baseline),
                source: Box::new(source),
            })?;
        let ns = r
            .timing
            .as_ref()
            .and_then(|t| t.gpu_sum_ns)
            .ok_or_else(|| TradeoffError::NoTimestamps {
                device: info.name.clone(),
            })?;
        Ok((r.frame, ns * 1e-6))
    };

    let n = configs.len();
    let mut errs = Vec::with_capacity(n);
    for i in 0..n {
        progress(Stage::Compile(i, n));
        let (frame, _) = render(i)?;
        errs.push(errors(&reference, &frame, options.tolerance)?);
    }
    progress(Stage::Compile(n, n));
    let mut runs = vec![Vec::with_capacity(options.repeats); n];
    for round in 0..options.repeats {
        for (i, r) in runs.iter_mut().enumerate() {
            progress(Stage::Timing(round * n + i, options.repeats * n));
            r.push(render(i)?.1);
        }
    }
    progress(Stage::Timing(options.repeats * n, options.repeats * n));

    let mut points: Vec<Point> = configs
        .into_iter()
        .zip(errs)
        .zip(runs)
        .map(|((config, errors), gpu_ms_runs)| Point {
            label: config.label(&baseline),
            baseline: config == baseline,
            gpu_ms: median(&gpu_ms_runs),
            gpu_ms_runs,
            errors,
            pareto: false,
            config,
        })
        .collect();
    mark_pareto(&mut points, options.metric);
    points.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    Ok(Tradeoff {
        scene: name.into(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        width: w,
        height: h,
        device: info.name.clone(),
        driver: format!("{} {}", info.driver_name, info.driver_info),
        timer: "gpu_sum_ns".into(),
        repeats: options.repeats,
        tolerance: options.tolerance,
        metric: options.metric,
        reference: ref_info,
        sweep: sweep.clone(),
        notes,
        points,
    })
}

/// Sets [`Point::pareto`] from (GPU time, metric).
pub fn mark_pareto(points: &mut [Point], metric: Metric) {
    let xy: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.gpu_ms, metric.of(&p.errors)))
        .collect();
    for (p, on) in points.iter_mut().zip(pareto_front(&xy)) {
        p.pareto = on;
    }
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Tradeoff {
    /// The configurations on the Pareto front, fastest first.
    pub fn front(&self) -> impl Iterator<Item = &Point> {
        self.points.iter().filter(|p| p.pareto)
    }

    /// The baseline point.
    pub fn baseline(&self) -> Option<&Point> {
        self.points.iter().find(|p| p.baseline)
    }

    /// The table printed by `sdfmarch tradeoff`: one row per configuration, fastest first,
    /// `*` marking the Pareto front.
    pub fn table(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "{} at {}x{} on {} ({}); GPU time = median of {} timestamp sums; reference: CPU f64, \
             {} steps, eps {:e} (floor {:e}), {}",
            self.scene,
            self.width,
            self.height,
            self.device,
            self.driver,
            self.repeats,
            self.reference.settings.max_steps,
            self.reference.settings.hit_epsilon,
            self.reference.settings.hit_epsilon_floor,
            match &self.reference.source {
                ReferenceSource::Computed { seconds, .. } => format!("computed in {seconds:.2} s"),
                ReferenceSource::Cached(p) => format!("cached ({})", p.display()),
            }
        );
        let _ = writeln!(
            o,
            "front: * = no other configuration is at least as fast and as accurate ({}); \
             wrong = flipped or |Δ| > {}",
            self.metric.name(),
            self.tolerance
        );
        let _ = writeln!(
            o,
            "  {:>6} {:>8} {:>4} {:>3} {:>5} {:>3} {:>4} {:>5} {:>9} {:>9} {:>8} {:>7} {:>7} {:>7}  label",
            "steps",
            "eps",
            "ω",
            "lip",
            "norm",
            "ao",
            "prec",
            "kern",
            "GPU ms",
            "RMSE",
            "max|Δ|",
            "wrong%",
            "holes%",
            "steps/px",
        );
        for p in &self.points {
            let c = &p.config;
            let e = &p.errors;
            let _ = writeln!(
                o,
                "{:>1} {:>6} {:>8.1e} {:>4} {:>3} {:>5} {:>3} {:>4} {:>5} {:>9.3} {:>9.3e} {:>8.3e} {:>7.3} {:>7.3} {:>8.1}  {}",
                if p.pareto { "*" } else { "" },
                c.max_steps,
                c.hit_epsilon,
                c.relaxation,
                if c.lipschitz { "on" } else { "off" },
                &normals_name(c.normals)[..4],
                c.ao_samples,
                c.precision,
                &variant_name(c.variant)[..4],
                p.gpu_ms,
                e.rmse,
                e.max_abs,
                e.wrong_percent,
                e.hole_percent,
                e.mean_steps,
                p.label
            );
        }
        for n in &self.notes {
            let _ = writeln!(o, "note: {n}");
        }
        o
    }

    /// CSV: a header and one row per configuration, fastest first.
    pub fn to_csv(&self) -> String {
        let mut o = String::from(
            "label,baseline,pareto,max_steps,hit_epsilon,relaxation,lipschitz,normals,ao_samples,\
             precision,kernel,gpu_ms_median,gpu_ms_min,gpu_ms_max,rmse,max_abs,wrong_pixels,\
             wrong_percent,hole_pixels,hole_percent,mean_steps,out_of_steps\n",
        );
        for p in &self.points {
            let c = &p.config;
            let e = &p.errors;
            let min = p.gpu_ms_runs.iter().copied().fold(f64::INFINITY, f64::min);
            let max = p.gpu_ms_runs.iter().copied().fold(0.0, f64::max);
            let _ = writeln!(
                o,
                "{},{},{},{},{:e},{},{},{},{},{},{},{},{},{},{:e},{:e},{},{},{},{},{},{}",
                csv_field(&p.label),
                p.baseline,
                p.pareto,
                c.max_steps,
                c.hit_epsilon,
                c.relaxation,
                c.lipschitz,
                normals_name(c.normals),
                c.ao_samples,
                c.precision,
                variant_name(c.variant),
                p.gpu_ms,
                min,
                max,
                e.rmse,
                e.max_abs,
                e.wrong,
                e.wrong_percent,
                e.holes,
                e.hole_percent,
                e.mean_steps,
                e.out_of_steps
            );
        }
        o
    }

    /// Pretty JSON of the whole study.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a tradeoff serialises")
    }

    /// Writes `<prefix>.csv`, `<prefix>.json`, `<prefix>.png` and `<prefix>.svg`; returns the
    /// paths written.
    pub fn write_all(&self, prefix: &Path) -> Result<Vec<PathBuf>> {
        let with = |ext: &str| {
            let mut s = prefix.as_os_str().to_owned();
            s.push(".");
            s.push(ext);
            PathBuf::from(s)
        };
        let (csv, json, png, svg) = (with("csv"), with("json"), with("png"), with("svg"));
        write_text(&csv, &self.to_csv())?;
        write_text(&json, &self.to_json())?;
        self.write_png(&png)?;
        self.write_svg(&svg)?;
        Ok(vec![csv, json, png, svg])
    }

    /// Writes the plot as PNG.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let (w, h) = PLOT_SIZE;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        {
            use plotters::prelude::*;
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|message| TradeoffError::Plot {
                path: path.into(),
                message,
            })?;
        }
        let img = image::RgbImage::from_raw(w, h, buf).expect("buffer of the plot's size");
        output::write_atomic(path, |tmp| img.save(tmp).map_err(|e| e.to_string()))?;
        Ok(())
    }

    /// Writes the plot as SVG.
    pub fn write_svg(&self, path: &Path) -> Result<()> {
        let mut text = String::new();
        {
            use plotters::prelude::*;
            let root = SVGBackend::with_string(&mut text, PLOT_SIZE).into_drawing_area();
            self.draw(&root).map_err(|message| TradeoffError::Plot {
                path: path.into(),
                message,
            })?;
        }
        write_text(path, &text)
    }

    /// Draws the plot: error against GPU time on log axes, every configuration a dot, the Pareto
    /// front red and joined, the baseline ringed. Zero errors sit on the bottom edge.
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        use plotters::prelude::*;
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        crate::report::plot::ensure_font();
        root.fill(&WHITE).map_err(err)?;
        let m = self.metric;
        let ys: Vec<f64> = self.points.iter().map(|p| m.of(&p.errors)).collect();
        let xs: Vec<f64> = self.points.iter().map(|p| p.gpu_ms).collect();
        let pos_min = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|x| *x > 0.0 && x.is_finite())
                .fold(f64::INFINITY, f64::min)
        };
        let max_of = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold(0.0, f64::max)
        };
        let (mut x0, mut x1) = (pos_min(&xs), max_of(&xs));
        let (mut y0, mut y1) = (pos_min(&ys), max_of(&ys));
        if !x0.is_finite() {
            (x0, x1) = (1e-3, 1.0);
        }
        if !y0.is_finite() {
            (y0, y1) = (1e-6, 1.0);
        }
        let (x0, x1) = (x0 / 1.3, x1 * 1.3);
        let (y0, y1) = (y0 / 2.0, y1 * 2.0);
        let floor = |y: f64| if y > 0.0 && y.is_finite() { y } else { y0 };
        let title = format!(
            "{}: error against GPU time ({}x{}, {})",
            self.scene, self.width, self.height, self.device
        );
        let mut chart = ChartBuilder::on(root)
            .caption(title, (crate::report::plot::FAMILY, 20))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("GPU time per frame (ms, median of timestamp sums)")
            .y_desc(m.title())
            .label_style((crate::report::plot::FAMILY, 13))
            .axis_desc_style((crate::report::plot::FAMILY, 15))
            .y_label_formatter(&|v| axis_number(*v))
            .x_label_formatter(&|v| axis_number(*v))
            .draw()
            .map_err(err)?;
        let others = RGBColor(90, 110, 170);
        chart
            .draw_series(
                self.points
                    .iter()
                    .filter(|p| !p.pareto)
                    .map(|p| Circle::new((p.gpu_ms, floor(m.of(&p.errors))), 4, others.filled())),
            )
            .map_err(err)?
            .label("configuration")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, others.filled()));
        let front: Vec<(f64, f64)> = self
            .front()
            .map(|p| (p.gpu_ms, floor(m.of(&p.errors))))
            .collect();
        chart
            .draw_series(LineSeries::new(front.iter().copied(), RED.stroke_width(2)))
            .map_err(err)?;
        chart
            .draw_series(front.iter().map(|&xy| Circle::new(xy, 5, RED.filled())))
            .map_err(err)?
            .label("Pareto front")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
        chart
            .draw_series(self.front().map(|p| {
                EmptyElement::at((p.gpu_ms, floor(m.of(&p.errors))))
                    + Text::new(
                        p.label.clone(),
                        (7, -15),
                        (crate::report::plot::FAMILY, 12).into_font(),
                    )
            }))
            .map_err(err)?;
        if let Some(b) = self.baseline() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (b.gpu_ms, floor(m.of(&b.errors))),
                    9,
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?
                .label("baseline (the scene's settings)")
                .legend(|(x, y)| Circle::new((x + 10, y), 6, BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((crate::report::plot::FAMILY, 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }
}

/// Tick positions of a log axis from `lo` to `hi`: 1, 2 and 5 times the powers of ten, or every
/// 1–9 multiple when the axis spans less than two decades.
fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi > lo && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let dense = hi / lo < 100.0;
    let mults: &[f64] = if dense {
        &[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
    } else {
        &[1.0, 2.0, 5.0]
    };
    let mut out = Vec::new();
    for k in (lo.log10().floor() as i32)..=(hi.log10().ceil() as i32) {
        for m in mults {
            let v = m * 10f64.powi(k);
            if v >= lo && v <= hi {
                out.push(v);
            }
        }
    }
    out
}

/// A tick label: two significant digits, plain decimals (no exponent) from 1e-4 to 1e5.
fn axis_number(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let mag = v.log10().floor();
    if !(-4.0..5.0).contains(&mag) {
        return format!("{v:.1e}");
    }
    let decimals = (1.0 - mag).max(0.0) as usize;
    let text = format!("{v:.decimals$}");
    if text.contains('.') {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        text
    }
}

/// Plot size in pixels.
const PLOT_SIZE: (u32, u32) = (1000, 640);

fn write_text(path: &Path, text: &str) -> Result<()> {
    output::write_file_atomic(path, text)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::NO_MATERIAL;

    #[test]
    fn pareto_marks_exactly_the_non_dominated_points() {
        let pts = [
            (1.0, 0.5),
            (2.0, 0.1),
            (2.0, 0.2), // same time as the second, worse
            (3.0, 0.1), // same error as the second, slower
            (4.0, 0.01),
            (0.5, 0.9),
            (4.0, 0.01), // duplicate of a front point
        ];
        assert_eq!(
            pareto_front(&pts),
            vec![true, true, false, false, true, true, true]
        );
        assert!(dominates((1.0, 1.0), (1.0, 2.0)));
        assert!(!dominates((1.0, 1.0), (1.0, 1.0)));
        assert!(!dominates((1.0, 3.0), (2.0, 2.0)));
    }

    #[test]
    fn tick_labels() {
        assert_eq!(axis_number(100.0), "100");
        assert_eq!(axis_number(20.0), "20");
        assert_eq!(axis_number(0.05), "0.05");
        assert_eq!(axis_number(0.25), "0.25");
        assert_eq!(axis_number(3.0), "3");
        assert_eq!(axis_number(1e-6), "1.0e-6");
        assert_eq!(
            log_ticks(25.0, 95.0),
            vec![30.0, 40.0, 50.0, 60.0, 70.0, 80.0, 90.0]
        );
        assert_eq!(log_ticks(0.004, 0.6).first(), Some(&0.005));
        assert_eq!(log_ticks(1e-6, 1.0).len(), 19);
    }

    #[test]
    fn medians() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    #[test]
    fn grid_and_one_at_a_time() {
        let scene = Scene::seed();
        let b = Config::of_scene(&scene);
        assert_eq!((b.max_steps, b.ao_samples), (256, 5));
        let sweep = Sweep {
            max_steps: vec![32, 256],
            relaxation: vec![1.0, 1.5],
            normals: vec![NormalMethod::Tetrahedron],
            ao_samples: vec![0, 5],
            grid: vec![SweepAxis::Steps, SweepAxis::Relaxation],
            ..Sweep::none()
        };
        let c = sweep.configurations(&b);
        // baseline (= steps 256, ω 1), 3 more grid points, tetrahedron, no AO.
        assert_eq!(c.len(), 6, "{c:#?}");
        assert_eq!(c[0], b);
        assert!(c.iter().any(|x| x.max_steps == 32 && x.relaxation == 1.5));
        assert!(
            c.iter()
                .any(|x| x.ao_samples == 0 && x.max_steps == 256 && x.relaxation == 1.0)
        );
        let labels: Vec<String> = c.iter().map(|x| x.label(&b)).collect();
        assert_eq!(labels[0], "baseline");
        assert!(
            labels.contains(&"steps 32, ω 1.5".to_string()),
            "{labels:?}"
        );
        assert!(labels.contains(&"no AO".to_string()), "{labels:?}");
        // Applied settings land in the scene; AO keeps the scene's spacing and strength.
        let s = c[1].apply(&scene);
        assert_eq!(s.settings.max_steps, c[1].max_steps);
        let ao3 = Config {
            ao_samples: 3,
            ..b.clone()
        }
        .apply(&scene);
        let ao = ao3.settings.ao.unwrap();
        assert_eq!((ao.samples, ao.spacing, ao.strength), (3, 0.1, 3.0));
        assert!(
            Config { ao_samples: 0, ..b }
                .apply(&scene)
                .settings
                .ao
                .is_none()
        );
    }

    #[test]
    fn sweep_validation_names_the_parameter() {
        let bad = Sweep {
            relaxation: vec![2.0],
            ..Sweep::none()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("--relaxation")
        );
        let bad = Sweep {
            max_steps: vec![0],
            ..Sweep::none()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .to_string()
                .starts_with("--steps")
        );
        assert!(Sweep::default().validate().is_ok());
    }

    #[test]
    fn cache_dir_rule() {
        let env = |pairs: &'static [(&'static str, &'static str)]| {
            move |k: &str| {
                pairs
                    .iter()
                    .find(|(n, _)| *n == k)
                    .map(|(_, v)| OsString::from(v))
            }
        };
        const ALL: &[(&str, &str)] = &[
            ("SDFMARCH_CACHE_DIR", "/o"),
            ("XDG_CACHE_HOME", "/x"),
            ("HOME", "/h"),
        ];
        assert_eq!(cache_dir_from(env(ALL)), Some(PathBuf::from("/o")));
        assert_eq!(
            cache_dir_from(env(&[("SDFMARCH_CACHE_DIR", ""), ("XDG_CACHE_HOME", "/x")])),
            Some(PathBuf::from("/x/sdfmarch"))
        );
        assert_eq!(
            cache_dir_from(env(&[("XDG_CACHE_HOME", "rel"), ("HOME", "/h")])),
            Some(PathBuf::from("/h/.cache/sdfmarch"))
        );
        assert_eq!(cache_dir_from(env(&[])), None);
    }

    #[test]
    fn frames_round_trip_and_reject_other_keys() {
        let mut f = Frame::new(3, 2);
        f.color[1] = [0.25, -1.0, f32::MAX, 1.0];
        f.depth[1] = 7.5;
        f.steps[1] = 99;
        f.material[1] = 4;
        f.outcome[1] = Outcome::Hit;
        f.outcome[2] = Outcome::MaxSteps;
        f.material[2] = NO_MATERIAL;
        let b = encode_frame(&f, "k1");
        assert_eq!(decode_frame(&b, "k1"), Some(f.clone()));
        assert_eq!(decode_frame(&b, "k2"), None);
        assert_eq!(decode_frame(&b[..b.len() - 1], "k1"), None);
        let mut bad = b.clone();
        *bad.last_mut().unwrap() = 9;
        assert_eq!(decode_frame(&bad, "k1"), None);
    }

    #[test]
    fn cache_key_follows_scene_size_and_settings() {
        let s = Scene::seed();
        let r = ReferenceSettings::default();
        let k = r.cache_key(&s, 40, 30);
        assert_ne!(k, r.cache_key(&s, 30, 40));
        let more = ReferenceSettings {
            max_steps: r.max_steps * 2,
            ..r.clone()
        };
        assert_ne!(k, more.cache_key(&s, 40, 30));
        let mut s2 = s.clone();
        s2.exposure += 0.1;
        assert_ne!(k, r.cache_key(&s2, 40, 30));
        assert_eq!(k, r.cache_key(&Scene::seed(), 40, 30));
    }
}
