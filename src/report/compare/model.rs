//! The comparison's data: sides (their syntax), settings, thresholds and the report.

use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use crate::frame::diff::{self, DiffStats};
use crate::precision::Precision;
use crate::render::{DeviceSelector, SoftBuiltins, Variant, VulkanSettings};
use crate::report::common::schema::Device;

use super::{Explanation, Limits, OracleVerdict, PairChoice, Thresholds};

/// The arguments after the executable that make `sdfmarch` run a child job.
pub const CHILD_ARGS: [&str; 2] = ["compare", "--child-job"];

/// The interior tolerance the command uses by default: the GPU tests' f32 bound
/// (`tests/gpu_vs_cpu.rs`), max abs difference per linear RGB channel.
pub const DEFAULT_TOLERANCE: f32 = 2e-4;

/// Errors of the compare report.
#[derive(Debug, thiserror::Error)]
pub enum CompareError {
    /// A `--side` value does not follow the side syntax.
    #[error("--side '{text}': {message}")]
    SideSyntax {
        /// The value as given.
        text: String,
        /// What is wrong, with the expected form.
        message: String,
    },
    /// A side could not be rendered (or its child process failed).
    #[error("side {index} '{label}' ({spec}): {message}")]
    Side {
        /// 1-based position of the side.
        index: usize,
        /// Its label.
        label: String,
        /// Its spec.
        spec: String,
        /// What went wrong.
        message: String,
    },
    /// Fewer than two sides.
    #[error("compare needs at least two sides (--side), got {0}")]
    TooFewSides(usize),
    /// A comparison parameter is invalid.
    #[error("{0}")]
    Invalid(String),
    /// The frames of two sides cannot be compared.
    #[error("sides {a} and {b}: {source}")]
    Diff {
        /// 1-based index of the first side.
        a: usize,
        /// 1-based index of the second side.
        b: usize,
        /// The diff error.
        source: diff::DiffError,
    },
    /// Writing an output failed.
    #[error(transparent)]
    Output(#[from] crate::frame::output::OutputError),
    /// A side's render failed (in a child process, which reports it to its parent).
    #[error("{0}")]
    Render(String),
    /// A child job file is unreadable or its results cannot be written.
    #[error("child job {}: {message}", path.display())]
    Child {
        /// The job file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Result of the compare report.
pub type Result<T, E = CompareError> = std::result::Result<T, E>;

/// What a side renders on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// The CPU reference; `None` renders in the comparison's precision.
    Cpu {
        /// The precision, when the side names one.
        precision: Option<Precision>,
    },
    /// A Vulkan device of the drivers the loader sees.
    Vulkan {
        /// Index or name part (as [`DeviceSelector`] parses it); `None` for the default device.
        device: Option<String>,
    },
    /// A frame saved by `sdfmarch render --frame` ([`crate::frame::codec`], with its
    /// metadata), rendered elsewhere.
    File {
        /// The frame file.
        path: PathBuf,
    },
    /// The independent f64 oracle ([`crate::oracle`]): the scene model's first surfaces found
    /// from the field's sign, shaded by the documented lighting model, on the CPU. Pairs with
    /// it are judged by [`crate::oracle::check`] ([`OracleVerdict`]).
    Oracle,
}

impl Target {
    /// The spec text of the target alone (`cpu:f64`, `vulkan:0`, ...).
    pub fn spec(&self) -> String {
        match self {
            Target::Cpu { precision: None } => "cpu".into(),
            Target::Cpu { precision: Some(p) } => format!("cpu:{p}"),
            Target::Vulkan { device: None } => "vulkan".into(),
            Target::Vulkan { device: Some(d) } => format!("vulkan:{d}"),
            Target::File { path } => format!("file:{}", path.display()),
            Target::Oracle => "oracle".into(),
        }
    }
}

/// One side of a comparison, parsed from `[LABEL=]SPEC` (see the module documentation).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Side {
    /// The label shown in the table and the files.
    pub label: String,
    /// The spec as written (without the label).
    pub spec: String,
    /// What renders.
    pub target: Target,
    /// The ICD manifest of an `icd:` side.
    pub icd: Option<PathBuf>,
    /// Extra environment of an `env:` side, in the order given.
    pub env: Vec<(String, String)>,
    /// Whether the label was given (`LABEL=`) rather than derived from the spec.
    pub labelled: bool,
}

pub(super) fn syntax(text: &str, message: impl Into<String>) -> CompareError {
    CompareError::SideSyntax {
        text: text.to_string(),
        message: message.into(),
    }
}

pub(super) const SIDE_FORMS: &str = "expected cpu[:f32|f64], vulkan[:DEVICE], icd:MANIFEST.json[:DEVICE], \
     file:FRAME, oracle or env:K=V[,K=V...]:SIDE, optionally after LABEL=";

impl std::str::FromStr for Side {
    type Err = CompareError;

    fn from_str(text: &str) -> Result<Side> {
        let full = text.trim();
        let (label, spec) = match full.split_once('=') {
            Some((l, rest)) if !l.contains(':') => {
                let l = l.trim();
                if l.is_empty() {
                    return Err(syntax(text, "the label before '=' is empty"));
                }
                (Some(l.to_string()), rest.trim())
            }
            _ => (None, full),
        };
        if spec.is_empty() {
            return Err(syntax(text, format!("no side given: {SIDE_FORMS}")));
        }
        let mut side = Side {
            label: String::new(),
            spec: spec.to_string(),
            target: Target::Cpu { precision: None },
            icd: None,
            env: Vec::new(),
            labelled: label.is_some(),
        };
        parse_spec(text, spec, &mut side)?;
        let file_name = |p: &std::path::Path| {
            p.file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_else(|| p.display().to_string())
        };
        side.label = label.unwrap_or_else(|| match (&side.icd, &side.target) {
            (Some(p), _) if side.env.is_empty() => format!("icd:{}", file_name(p)),
            (None, Target::File { path }) => format!("file:{}", file_name(path)),
            _ => spec.to_string(),
        });
        if matches!(side.target, Target::File { .. }) && !side.env.is_empty() {
            return Err(syntax(
                text,
                "a file: side is a saved frame; env: cannot change how it was rendered",
            ));
        }
        if side.target == Target::Oracle && !side.env.is_empty() {
            return Err(syntax(
                text,
                "the oracle renders on the CPU in this process; env: cannot change it",
            ));
        }
        Ok(side)
    }
}

pub(super) fn valid_env_key(k: &str) -> bool {
    let mut chars = k.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

pub(super) fn parse_spec(text: &str, spec: &str, side: &mut Side) -> Result<()> {
    if let Some(rest) = spec.strip_prefix("env:") {
        let Some((vars, inner)) = rest.split_once(':') else {
            return Err(syntax(
                text,
                "env: needs variables and a side, e.g. env:LP_NATIVE_VECTOR_WIDTH=128:vulkan",
            ));
        };
        for kv in vars.split(',') {
            let Some((k, v)) = kv.split_once('=') else {
                return Err(syntax(
                    text,
                    format!("env: '{kv}' is not K=V (e.g. LP_NATIVE_VECTOR_WIDTH=128)"),
                ));
            };
            if !valid_env_key(k) {
                return Err(syntax(
                    text,
                    format!(
                        "env: '{k}' is not a variable name (letters, digits and _, not first a digit)"
                    ),
                ));
            }
            side.env.push((k.to_string(), v.to_string()));
        }
        return parse_spec(text, inner, side);
    }
    if let Some(rest) = spec.strip_prefix("icd:") {
        // The manifest ends at its `.json`; what follows a `:` after it selects the device.
        let lower = rest.to_ascii_lowercase();
        let (path, device) = match lower.rfind(".json:") {
            Some(at) if !lower.ends_with(".json") => (&rest[..at + 5], Some(&rest[at + 6..])),
            _ => (rest, None),
        };
        if path.is_empty() {
            return Err(syntax(
                text,
                "icd: needs the path of an ICD manifest, e.g. \
                 icd:/usr/share/vulkan/icd.d/lvp_icd.x86_64.json",
            ));
        }
        side.icd = Some(PathBuf::from(path));
        side.target = Target::Vulkan {
            device: vulkan_device(text, device)?,
        };
        return Ok(());
    }
    if let Some(path) = spec.strip_prefix("file:") {
        if path.is_empty() {
            return Err(syntax(
                text,
                "file: needs a frame written by `sdfmarch render --frame FILE`",
            ));
        }
        side.target = Target::File {
            path: PathBuf::from(path),
        };
        return Ok(());
    }
    if spec == "vulkan" {
        side.target = Target::Vulkan { device: None };
        return Ok(());
    }
    if let Some(d) = spec.strip_prefix("vulkan:") {
        side.target = Target::Vulkan {
            device: vulkan_device(text, Some(d))?,
        };
        return Ok(());
    }
    if spec == "cpu" {
        side.target = Target::Cpu { precision: None };
        return Ok(());
    }
    if spec == "oracle" {
        side.target = Target::Oracle;
        return Ok(());
    }
    if let Some(p) = spec.strip_prefix("cpu:") {
        let precision = p
            .parse::<Precision>()
            .map_err(|e| syntax(text, format!("cpu:{p}: {e}")))?;
        side.target = Target::Cpu {
            precision: Some(precision),
        };
        return Ok(());
    }
    Err(syntax(text, format!("unknown side '{spec}': {SIDE_FORMS}")))
}

pub(super) fn vulkan_device(text: &str, device: Option<&str>) -> Result<Option<String>> {
    match device {
        None => Ok(None),
        Some(d) => {
            d.parse::<DeviceSelector>().map_err(|e| syntax(text, e))?;
            Ok(Some(d.trim().to_string()))
        }
    }
}

/// Makes the sides' labels unique: a label given twice (`LABEL=`) is an error; derived labels
/// that collide (two manifests of the same file name, `vulkan` twice) get the folder above the
/// file (`icd:mesa-backports/lvp_icd.json`), then `#N` (the side's number).
pub fn unique_labels(sides: &mut [Side]) -> Result<()> {
    for (i, a) in sides.iter().enumerate() {
        if let Some(j) = sides[i + 1..]
            .iter()
            .position(|b| a.labelled && b.labelled && a.label == b.label)
        {
            return Err(CompareError::Invalid(format!(
                "the label '{}' is given to sides {} and {}: labels name the sides in the table \
                 and the files, so they must differ",
                a.label,
                i + 1,
                i + j + 2
            )));
        }
    }
    // Every colliding derived label is lengthened together, so that none is left as it was.
    let colliding = |sides: &[Side]| -> Vec<usize> {
        (0..sides.len())
            .filter(|&k| {
                !sides[k].labelled
                    && sides
                        .iter()
                        .enumerate()
                        .any(|(j, o)| j != k && o.label == sides[k].label)
            })
            .collect()
    };
    let parent = |p: &std::path::Path| {
        let dir = p.parent()?.file_name()?.to_string_lossy().into_owned();
        Some(format!("{dir}/{}", p.file_name()?.to_string_lossy()))
    };
    for k in colliding(sides) {
        let longer = match (&sides[k].icd, &sides[k].target) {
            (Some(p), _) if sides[k].env.is_empty() => parent(p).map(|n| format!("icd:{n}")),
            (None, Target::File { path }) => parent(path).map(|n| format!("file:{n}")),
            _ => None,
        };
        if let Some(l) = longer {
            sides[k].label = l;
        }
    }
    for k in colliding(sides) {
        sides[k].label = format!("{}#{}", sides[k].label, k + 1);
    }
    Ok(())
}

impl Side {
    /// Whether the side renders in a child process (`icd:` and `env:` sides).
    pub fn in_child(&self) -> bool {
        self.icd.is_some() || !self.env.is_empty()
    }

    /// The environment the child process gets on top of the parent's: the `env:` variables,
    /// then for an `icd:` side `VK_DRIVER_FILES` and `VK_ICD_FILENAMES` (older loaders).
    pub fn child_env(&self) -> Vec<(String, String)> {
        let mut env = self.env.clone();
        if let Some(icd) = &self.icd {
            let p = icd.display().to_string();
            env.push(("VK_DRIVER_FILES".into(), p.clone()));
            env.push(("VK_ICD_FILENAMES".into(), p));
        }
        env
    }
}

/// The size and settings every side renders with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareSettings {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Precision of the Vulkan sides and of `cpu` sides that name none.
    pub precision: Precision,
    /// Kernel variant of the Vulkan sides.
    pub kernel: Variant,
    /// Workgroup size of the Vulkan sides.
    pub workgroup: [u32; 2],
    /// Tile size of the Vulkan sides.
    pub tile: [u32; 2],
    /// Enable the Vulkan validation layer on the Vulkan sides (its problems are reported). The
    /// default is on when `SDFMARCH_VALIDATION=1` ([`crate::gpu::validation_from_env`]).
    pub validation: bool,
    /// Builtins the Vulkan sides compute in software (none, except in `--explain`'s
    /// re-renders).
    #[serde(default)]
    pub soft_builtins: SoftBuiltins,
    /// The `sdfmarch` executable that renders child sides; `None` is the running executable
    /// (right for the command; tests of the library pass `CARGO_BIN_EXE_sdfmarch`).
    #[serde(skip)]
    pub executable: Option<PathBuf>,
}

impl Default for CompareSettings {
    fn default() -> Self {
        let v = VulkanSettings::default();
        CompareSettings {
            width: 320,
            height: 240,
            precision: Precision::F32,
            kernel: Variant::Specialised,
            workgroup: v.workgroup,
            tile: v.tile,
            validation: crate::render::validation_from_env(),
            soft_builtins: SoftBuiltins::NONE,
            executable: None,
        }
    }
}

impl CompareSettings {
    pub(super) fn vulkan(&self) -> VulkanSettings {
        VulkanSettings {
            precision: self.precision,
            variant: self.kernel,
            workgroup: self.workgroup,
            tile: self.tile,
            soft_builtins: self.soft_builtins,
            ..VulkanSettings::default()
        }
    }
}

/// Validation-layer result of a Vulkan side.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidationSummary {
    /// Messages recorded over the context's life.
    pub messages: usize,
    /// The warnings and errors among them.
    pub problems: Vec<String>,
}

/// What a side rendered on, how, and how long it took.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SideInfo {
    /// 1-based position of the side.
    pub index: usize,
    /// Its label.
    pub label: String,
    /// Its spec.
    pub spec: String,
    /// `vulkan`, `cpu`, or `frame` (a frame handed in by the caller).
    pub backend: String,
    /// Precision of the render.
    pub precision: Precision,
    /// The device and driver it rendered on, in the shape of every report's device: for the
    /// CPU reference the CPU model (and rayon threads) as `name`, `device_type` `host`, the
    /// driver `sdfmarch CPU reference`; `oracle` for the oracle; `name` `given frame` for a
    /// frame handed in by the caller.
    pub device: Device,
    /// Process id of the child that rendered the side; `None` when rendered in-process.
    pub child_pid: Option<u32>,
    /// The extra environment the child was given (`icd:` adds `VK_DRIVER_FILES` and
    /// `VK_ICD_FILENAMES`), each checked to have been seen by the child.
    pub env: Vec<(String, String)>,
    /// Wall time of the render, kernel compilation included, in seconds.
    pub wall_s: f64,
    /// Scene → SPIR-V + pipeline time in seconds (0 for the CPU).
    pub compile_s: f64,
    /// Summed GPU time of the tiles in seconds, when the device has timestamps.
    pub gpu_s: Option<f64>,
    /// The validation layer's verdict, when it was enabled.
    pub validation: Option<ValidationSummary>,
    /// Whether every Vulkan object was freed at teardown (`None` for the CPU).
    pub teardown_clean: Option<bool>,
    /// A `file:` side's metadata (where, on what and how it was rendered).
    #[serde(default)]
    pub frame: Option<crate::frame::codec::FrameMeta>,
    /// The precision of the builtins `--explain` swaps, as `sdfmarch probe` measured them on
    /// the side's device (empty unless explaining a Vulkan side).
    #[serde(default)]
    pub builtins: Vec<BuiltinPrecision>,
}

/// A builtin's largest error on a device, from its probe.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BuiltinPrecision {
    /// The builtin (`sin`, `cos`, `pow`).
    pub builtin: String,
    /// Largest absolute error against f64 over the range the kernels call it on.
    pub max_abs: f64,
    /// Largest error in ULPs there.
    pub max_ulps: f64,
}

impl SideInfo {
    /// `device (driver driver_info, version V)` for tables and captions.
    pub fn description(&self) -> String {
        format!(
            "{} ({} {}, version {})",
            self.device.name,
            self.device.driver_name,
            self.device.driver_info,
            self.device.driver_version
        )
    }
}

/// The comparison of two sides.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PairReport {
    /// 1-based index of side A.
    pub a: usize,
    /// 1-based index of side B.
    pub b: usize,
    /// Label of side A.
    pub a_label: String,
    /// Label of side B.
    pub b_label: String,
    /// The metrics of [`diff::diff`] (B against A). JSON `null` stands for an infinite value
    /// (the PSNR of identical frames).
    pub stats: DiffStats,
    /// Percentages of the pixels that agree, differ in the interior, flip.
    pub percent: PairPercent,
    /// The difference heat map, once written.
    pub heat_map: Option<PathBuf>,
    /// The difference that maps to the top of the heat map's ramp.
    pub heat_scale: f32,
    /// How the scale was chosen: `p99` (the 99th percentile of the differing interior pixels'
    /// largest channel difference, so a few outliers do not darken the rest), `given`
    /// (`--heat-scale`), or `none` (no interior pixel differs).
    pub heat_scale_rule: String,
    /// With the oracle as one side, the other side's frame judged by the oracle (then
    /// `--max-interior-pixels` holds its colour differences and `--max-flips` its wrong pixels).
    pub oracle: Option<OracleVerdict>,
    /// The limits the pair was held to (empty: nothing checked).
    pub limits: Limits,
    /// Whether the pair is within every threshold (and every pixel was computed).
    pub pass: bool,
    /// The thresholds it breaks, in words.
    pub failures: Vec<String>,
}

impl PairReport {
    /// `pass`, `FAIL`, or `-` when no threshold applied and nothing failed.
    pub fn verdict(&self) -> &'static str {
        if !self.pass {
            "FAIL"
        } else if self.limits.is_empty() {
            "-"
        } else {
            "pass"
        }
    }
}

/// A side's distance to the referee (`--reference`), for the ranking.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Rank {
    /// 1-based position in the ranking (1: closest to the referee).
    pub place: usize,
    /// The side.
    pub index: usize,
    /// Its label.
    pub label: String,
    /// Interior pixels beyond the tolerance against the referee.
    pub interior_differ: usize,
    /// Flips against the referee.
    pub flips: usize,
    /// RMSE against the referee.
    pub rmse: f64,
    /// Largest interior difference against the referee.
    pub max_abs_interior: f32,
    /// With the oracle as the referee: pixels it excused (near misses, material edges, rays
    /// out of steps, surfaces at the far plane), not counted.
    pub excused: Option<usize>,
}

/// Shares of the image in percent.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PairPercent {
    /// Interior pixels within the tolerance.
    pub agree: f64,
    /// Interior pixels beyond the tolerance.
    pub interior_differ: f64,
    /// Pixels whose hit/miss state or material differs.
    pub flips: f64,
}

/// A whole comparison: the sides, every pair, the verdict and the files written.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompareReport {
    /// The scene's name (its file, or `built-in seed scene`).
    pub scene: String,
    /// The scene's content hash (hex), the same on every side.
    pub scene_hash: String,
    /// Size and settings of every side.
    pub settings: CompareSettings,
    /// Interior tolerance (max abs per linear RGB channel).
    pub tolerance: f32,
    /// Pass thresholds.
    pub thresholds: Thresholds,
    /// Which pairs were compared.
    pub pair_choice: PairChoice,
    /// The sides, in the order given.
    pub sides: Vec<SideInfo>,
    /// The compared pairs, in order.
    pub pairs: Vec<PairReport>,
    /// With a referee, the other sides from closest to farthest (fewest interior differences
    /// and flips, then smallest RMSE).
    pub ranking: Vec<Rank>,
    /// Warnings about the sides (two sides on the same driver), one line each.
    pub warnings: Vec<String>,
    /// Whether any threshold was given (without one nothing was checked, which is not a pass).
    pub checked: bool,
    /// Whether every pair passes.
    pub pass: bool,
    /// What `--explain` found, one entry per explained pair.
    pub explanations: Vec<Explanation>,
    /// The contact sheet, once written.
    pub contact_sheet: Option<PathBuf>,
    /// The JSON report, once written.
    pub json: Option<PathBuf>,
}

impl CompareReport {
    /// The sides whose Vulkan validation layer reported warnings or errors, or whose teardown
    /// leaked objects, one line each (empty when every side is clean).
    pub fn unclean_sides(&self) -> Vec<String> {
        let mut out = Vec::new();
        for i in &self.sides {
            if let Some(v) = &i.validation
                && !v.problems.is_empty()
            {
                out.push(format!(
                    "side {} '{}': the validation layer reported {} warnings or errors, first: {}",
                    i.index,
                    i.label,
                    v.problems.len(),
                    v.problems[0]
                ));
            }
            if i.teardown_clean == Some(false) {
                out.push(format!(
                    "side {} '{}': Vulkan objects leaked at teardown",
                    i.index, i.label
                ));
            }
        }
        out
    }
}
