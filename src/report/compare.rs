//! The `compare` report: one scene rendered on several *sides* (Vulkan devices, Vulkan drivers
//! given by their ICD manifest, sides with extra environment, the CPU reference in f32 or f64),
//! every pair of frames diffed with [`crate::diff`] (the same metrics the tests use), with a
//! difference heat map per pair, a contact sheet, a JSON report and a printed table.
//!
//! # Sides
//!
//! A side is written `[LABEL=]SPEC`:
//!
//! | `SPEC` | renders |
//! |---|---|
//! | `cpu`, `cpu:f32`, `cpu:f64` | the CPU reference, in the given precision (`cpu`: the comparison's precision) |
//! | `vulkan` | the default Vulkan device (discrete, integrated, virtual, CPU, in that order) |
//! | `vulkan:DEVICE` | the Vulkan device with that index, or whose name contains `DEVICE` |
//! | `icd:MANIFEST[:DEVICE]` | the default device (or `DEVICE`) of the driver whose ICD manifest (`.json`) is `MANIFEST`, in a child process whose loader sees only that driver (`VK_DRIVER_FILES` and `VK_ICD_FILENAMES` set to the manifest) |
//! | `env:K=V[,K=V...]:SPEC` | `SPEC` in a child process with these extra environment variables (values cannot hold `:` or `,`) |
//!
//! `LABEL` names the side in the table and files (it cannot contain `:` or `=`); without one the
//! label is the spec itself (for `icd:` sides, `icd:` and the manifest's file name). Child
//! processes run the same `sdfmarch` executable (`compare --child-job FILE`, hidden): the parent
//! writes the job (the scene as RON with its content hash, the size and the settings), the child
//! renders, writes the frame ([`crate::frame_io`]) and its device description, and reports which
//! of the variables it was given it saw; the parent checks the scene hash and the variables.
//!
//! Every side renders the same scene at the same size with the same settings
//! ([`CompareSettings`]); [`SideInfo`] records each side's device, driver and version.
//!
//! ```
//! use sdfmarch::report::compare::{Side, Target};
//!
//! let s: Side = "lvp128=env:LP_NATIVE_VECTOR_WIDTH=128:vulkan:llvmpipe".parse().unwrap();
//! assert_eq!(s.label, "lvp128");
//! assert_eq!(s.target, Target::Vulkan { device: Some("llvmpipe".into()) });
//! assert_eq!(s.env, [("LP_NATIVE_VECTOR_WIDTH".to_string(), "128".to_string())]);
//! assert!(s.in_child());
//! assert!("vulkan:".parse::<Side>().is_err());
//! ```

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use image::{ImageBuffer, Rgb, RgbImage};
use serde::{Deserialize, Serialize};

use crate::Precision;
use crate::codegen::Variant;
use crate::diff::{self, DiffStats};
use crate::frame::Frame;
use crate::gpu::{DeviceSelector, GpuOptions, Severity, teardown};
use crate::render::{VulkanRenderer, VulkanSettings, render_cpu};
use crate::scene::Scene;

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
    Output(#[from] crate::output::OutputError),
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
}

impl Target {
    /// The spec text of the target alone (`cpu:f64`, `vulkan:0`, ...).
    pub fn spec(&self) -> String {
        match self {
            Target::Cpu { precision: None } => "cpu".into(),
            Target::Cpu { precision: Some(p) } => format!("cpu:{p}"),
            Target::Vulkan { device: None } => "vulkan".into(),
            Target::Vulkan { device: Some(d) } => format!("vulkan:{d}"),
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
}

fn syntax(text: &str, message: impl Into<String>) -> CompareError {
    CompareError::SideSyntax {
        text: text.to_string(),
        message: message.into(),
    }
}

const SIDE_FORMS: &str = "expected cpu[:f32|f64], vulkan[:DEVICE], icd:MANIFEST.json[:DEVICE] \
     or env:K=V[,K=V...]:SIDE, optionally after LABEL=";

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
        };
        parse_spec(text, spec, &mut side)?;
        side.label = label.unwrap_or_else(|| match &side.icd {
            Some(p) if side.env.is_empty() => format!(
                "icd:{}",
                p.file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_else(|| p.display().to_string())
            ),
            _ => spec.to_string(),
        });
        Ok(side)
    }
}

fn valid_env_key(k: &str) -> bool {
    let mut chars = k.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

fn parse_spec(text: &str, spec: &str, side: &mut Side) -> Result<()> {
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

fn vulkan_device(text: &str, device: Option<&str>) -> Result<Option<String>> {
    match device {
        None => Ok(None),
        Some(d) => {
            d.parse::<DeviceSelector>().map_err(|e| syntax(text, e))?;
            Ok(Some(d.trim().to_string()))
        }
    }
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

/// Which kernel the Vulkan sides compile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum KernelChoice {
    /// Only the code the scene uses.
    #[default]
    Specialised,
    /// Every shading feature, switched at run time.
    AllFeatures,
}

impl From<KernelChoice> for Variant {
    fn from(k: KernelChoice) -> Variant {
        match k {
            KernelChoice::Specialised => Variant::Specialised,
            KernelChoice::AllFeatures => Variant::AllFeatures,
        }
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
    pub kernel: KernelChoice,
    /// Workgroup size of the Vulkan sides.
    pub workgroup: [u32; 2],
    /// Tile size of the Vulkan sides.
    pub tile: [u32; 2],
    /// Enable the Vulkan validation layer on the Vulkan sides (its problems are reported). The
    /// default is on when `SDFMARCH_VALIDATION=1` ([`crate::gpu::validation_from_env`]).
    pub validation: bool,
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
            kernel: KernelChoice::Specialised,
            workgroup: v.workgroup,
            tile: v.tile,
            validation: crate::gpu::validation_from_env(),
            executable: None,
        }
    }
}

impl CompareSettings {
    fn vulkan(&self) -> VulkanSettings {
        VulkanSettings {
            precision: self.precision,
            variant: self.kernel.into(),
            workgroup: self.workgroup,
            tile: self.tile,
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
    /// Device name (the CPU model for the CPU reference).
    pub device: String,
    /// Device type (`discrete-gpu`, ..., `cpu`; `host` for the CPU reference).
    pub device_type: String,
    /// Driver name (`sdfmarch CPU reference` for the CPU reference).
    pub driver: String,
    /// Driver information (for Mesa, its version and LLVM's).
    pub driver_info: String,
    /// Driver version, decoded with the vendor's scheme (the crate version for the CPU).
    pub driver_version: String,
    /// Vulkan API version of the device (empty for the CPU).
    pub api_version: String,
    /// Device UUID (empty for the CPU).
    pub device_uuid: String,
    /// The device's default subgroup size (0 for the CPU).
    pub subgroup_size: u32,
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
}

impl SideInfo {
    /// `device (driver driver_info, version V)` for tables and captions.
    pub fn description(&self) -> String {
        format!(
            "{} ({} {}, version {})",
            self.device, self.driver, self.driver_info, self.driver_version
        )
    }
}

/// A side's frame with what it rendered on.
#[derive(Debug, Clone)]
pub struct SideRender {
    /// The frame.
    pub frame: Frame,
    /// The side's description.
    pub info: SideInfo,
}

impl SideRender {
    /// A side whose frame comes from elsewhere (a file, a test), with backend `frame`.
    pub fn from_frame(index: usize, label: &str, frame: Frame) -> SideRender {
        SideRender {
            info: SideInfo {
                index,
                label: label.to_string(),
                spec: "frame".into(),
                backend: "frame".into(),
                precision: Precision::F32,
                device: "given frame".into(),
                device_type: String::new(),
                driver: String::new(),
                driver_info: String::new(),
                driver_version: String::new(),
                api_version: String::new(),
                device_uuid: String::new(),
                subgroup_size: 0,
                child_pid: None,
                env: Vec::new(),
                wall_s: 0.0,
                compile_s: 0.0,
                gpu_s: None,
                validation: None,
                teardown_clean: None,
            },
            frame,
        }
    }
}

/// Renders a side in this process (its `env:`/`icd:` parts, if any, are ignored: the caller is
/// the child that has them).
fn render_here(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let (w, h) = (settings.width, settings.height);
    let blank = SideRender::from_frame(index, &side.label, Frame::new(0, 0)).info;
    match &side.target {
        Target::Cpu { precision } => {
            let precision = precision.unwrap_or(settings.precision);
            let r = render_cpu(scene, w, h, precision, &|_| {});
            let threads = rayon::current_num_threads();
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "cpu".into(),
                    precision,
                    device: format!(
                        "{} ({threads} rayon thread{})",
                        super::machine::cpu_model().unwrap_or_else(|| "host CPU".into()),
                        if threads == 1 { "" } else { "s" }
                    ),
                    device_type: "host".into(),
                    driver: "sdfmarch CPU reference".into(),
                    driver_info: format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
                    driver_version: env!("CARGO_PKG_VERSION").into(),
                    wall_s: r.wall.as_secs_f64(),
                    ..blank
                },
            })
        }
        Target::Vulkan { device } => {
            let selector = device
                .as_deref()
                .map(str::parse::<DeviceSelector>)
                .transpose()?;
            let renderer = VulkanRenderer::new(&GpuOptions {
                device: selector,
                validation: settings.validation,
                ..GpuOptions::default()
            })
            .map_err(|e| format!("opening the Vulkan device: {e}"))?;
            let dev = renderer.context().info().clone();
            let result = renderer.render(scene, w, h, &settings.vulkan(), &mut |_, _| {});
            let report = teardown(renderer.into_context());
            let r = result.map_err(|e| format!("rendering on {}: {e}", dev.name))?;
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "vulkan".into(),
                    precision: settings.precision,
                    device: dev.name,
                    device_type: dev.device_type,
                    driver: dev.driver_name,
                    driver_info: dev.driver_info,
                    driver_version: dev.driver_version,
                    api_version: dev.api_version,
                    device_uuid: dev.device_uuid,
                    subgroup_size: dev.subgroup_size,
                    wall_s: r.wall.as_secs_f64(),
                    compile_s: (r.compile + r.pipeline).as_secs_f64(),
                    gpu_s: r
                        .timing
                        .as_ref()
                        .and_then(|t| t.gpu_sum_ns)
                        .map(|ns| ns * 1e-9),
                    validation: settings.validation.then(|| ValidationSummary {
                        messages: report.messages,
                        problems: report
                            .problems
                            .iter()
                            .filter(|m| m.severity >= Severity::Warning)
                            .map(|m| m.to_string())
                            .collect(),
                    }),
                    teardown_clean: Some(report.leaked.is_empty()),
                    ..blank
                },
            })
        }
    }
}

/// The job a parent hands to a child process.
#[derive(Debug, Serialize, Deserialize)]
struct ChildJob {
    index: usize,
    side: String,
    scene_ron: String,
    scene_hash: u64,
    settings: CompareSettings,
    /// The variables the parent set, which the child reports back as it sees them.
    env: Vec<(String, String)>,
    frame_path: PathBuf,
    info_path: PathBuf,
}

/// What a child writes beside the frame.
#[derive(Debug, Serialize, Deserialize)]
struct ChildResult {
    info: SideInfo,
    /// The job's variables as the child saw them (`None` when unset).
    env_seen: Vec<(String, Option<String>)>,
}

/// Runs a child job (what `sdfmarch compare --child-job FILE` does): renders the job's side in
/// this process and writes the frame and its description where the job says.
pub fn run_child_job(path: &Path) -> Result<()> {
    let fail = |message: String| CompareError::Child {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let job: ChildJob = serde_json::from_str(&text).map_err(|e| fail(e.to_string()))?;
    let scene = Scene::from_ron_str(&job.scene_ron, "the parent's scene").map_err(|e| {
        fail(format!(
            "the scene did not survive the trip to the child: {e}"
        ))
    })?;
    if scene.content_hash() != job.scene_hash {
        return Err(fail(format!(
            "the scene changed on the way to the child (hash {:016x}, expected {:016x})",
            scene.content_hash(),
            job.scene_hash
        )));
    }
    let side: Side = job.side.parse()?;
    let mut render =
        render_here(job.index, &side, &scene, &job.settings).map_err(CompareError::Render)?;
    render.info.child_pid = Some(std::process::id());
    let result = ChildResult {
        info: render.info,
        env_seen: job
            .env
            .iter()
            .map(|(k, _)| (k.clone(), std::env::var(k).ok()))
            .collect(),
    };
    crate::frame_io::write_frame_file(&render.frame, &job.frame_path)
        .map_err(|e| fail(e.to_string()))?;
    let json = serde_json::to_string(&result).map_err(|e| fail(e.to_string()))?;
    std::fs::write(&job.info_path, json)
        .map_err(|e| fail(format!("{}: {e}", job.info_path.display())))
}

/// A scratch folder for one child job, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new() -> std::io::Result<Scratch> {
        static NEXT: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "sdfmarch-compare-{}-{}",
            std::process::id(),
            NEXT.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir)?;
        Ok(Scratch(dir))
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The last lines of a child's stderr, without the CLI's `error: ` prefix.
fn child_message(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let tail = lines[lines.len().saturating_sub(6)..].join("\n");
    tail.strip_prefix("error: ").unwrap_or(&tail).to_string()
}

fn render_in_child(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let mut side = side.clone();
    if let Some(icd) = &side.icd {
        let abs = std::fs::canonicalize(icd)
            .map_err(|e| format!("the ICD manifest {} cannot be read: {e}", icd.display()))?;
        if !abs.is_file() {
            return Err(format!("the ICD manifest {} is not a file", icd.display()));
        }
        side.icd = Some(abs);
    }
    let exe = match &settings.executable {
        Some(p) => p.clone(),
        None => std::env::current_exe()
            .map_err(|e| format!("cannot find the sdfmarch executable for the child: {e}"))?,
    };
    let scratch = Scratch::new().map_err(|e| format!("cannot make a scratch folder: {e}"))?;
    let env = side.child_env();
    let job = ChildJob {
        index,
        side: side.target.spec(),
        scene_ron: scene.to_ron(),
        scene_hash: scene.content_hash(),
        settings: settings.clone(),
        env: env.clone(),
        frame_path: scratch.0.join("frame.bin"),
        info_path: scratch.0.join("info.json"),
    };
    let job_path = scratch.0.join("job.json");
    let json = serde_json::to_string(&job).map_err(|e| e.to_string())?;
    std::fs::write(&job_path, json).map_err(|e| format!("{}: {e}", job_path.display()))?;
    let mut cmd = Command::new(&exe);
    cmd.args(CHILD_ARGS).arg(&job_path);
    if side.icd.is_some() {
        // Only the named driver: drop additions the parent's environment may make.
        cmd.env_remove("VK_ADD_DRIVER_FILES");
    }
    cmd.envs(env.iter().map(|(k, v)| (k, v)));
    let out = cmd
        .output()
        .map_err(|e| format!("cannot start the child {}: {e}", exe.display()))?;
    if !out.status.success() {
        return Err(format!(
            "the child process failed ({}): {}",
            out.status,
            child_message(&out.stderr)
        ));
    }
    let frame = crate::frame_io::read_frame_file(&job.frame_path)
        .map_err(|e| format!("reading the child's frame: {e}"))?;
    let text = std::fs::read_to_string(&job.info_path)
        .map_err(|e| format!("reading the child's description: {e}"))?;
    let result: ChildResult =
        serde_json::from_str(&text).map_err(|e| format!("the child's description: {e}"))?;
    for ((k, v), (seen_k, seen)) in env.iter().zip(&result.env_seen) {
        if k != seen_k || seen.as_deref() != Some(v.as_str()) {
            return Err(format!(
                "the child did not see {k}={v} (it saw {})",
                seen.as_deref().unwrap_or("nothing")
            ));
        }
    }
    if result.env_seen.len() != env.len() {
        return Err("the child reported another environment than it was given".into());
    }
    if (frame.width, frame.height) != (settings.width, settings.height) {
        return Err(format!(
            "the child rendered {}x{}, not {}x{}",
            frame.width, frame.height, settings.width, settings.height
        ));
    }
    let mut info = result.info;
    info.label = side.label.clone();
    info.spec = side.spec.clone();
    info.env = env;
    Ok(SideRender { frame, info })
}

/// Renders one side (`index` is its 1-based position), in this process or in a child; errors
/// name the side.
pub fn render_side(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> Result<SideRender> {
    let start = Instant::now();
    let result = if side.in_child() {
        render_in_child(index, side, scene, settings)
    } else {
        render_here(index, side, scene, settings)
    };
    let mut r = result.map_err(|message| CompareError::Side {
        index,
        label: side.label.clone(),
        spec: side.spec.clone(),
        message,
    })?;
    r.info.index = index;
    r.info.label = side.label.clone();
    if side.in_child() {
        // The child's own time excludes process start and loading; report what the user waited.
        r.info.wall_s = start.elapsed().as_secs_f64();
    }
    Ok(r)
}

/// Pass thresholds, applied to every pair.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Thresholds {
    /// Largest RMSE (linear RGB) a pair may have.
    pub max_rmse: Option<f64>,
    /// Most interior pixels a pair may have beyond the tolerance.
    pub max_interior_pixels: Option<usize>,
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
    /// Whether the pair is within every threshold.
    pub pass: bool,
    /// The thresholds it breaks, in words.
    pub failures: Vec<String>,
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

/// Compares side B against side A with an interior tolerance and checks the thresholds.
pub fn pair_report(
    a: &SideRender,
    b: &SideRender,
    tolerance: f32,
    thresholds: &Thresholds,
) -> Result<PairReport> {
    let stats = diff::diff(&a.frame, &b.frame, tolerance).map_err(|source| CompareError::Diff {
        a: a.info.index,
        b: b.info.index,
        source,
    })?;
    let mut failures = Vec::new();
    // Pixels a side could not compute are no measurement of it, whatever the thresholds.
    for side in [a, b] {
        let cut = side.frame.loop_limited();
        if cut > 0 {
            failures.push(format!(
                "side {} '{}' did not compute {cut} pixels: {} ended the kernel's loops early \
                 (its loop limit; outcome 'loop limit' in the frame)",
                side.info.index, side.info.label, side.info.device
            ));
        }
    }
    if let Some(max) = thresholds.max_rmse
        && (stats.rmse.is_nan() || stats.rmse > max)
    {
        failures.push(format!("RMSE {:.3e} > --max-rmse {max:.3e}", stats.rmse));
    }
    if let Some(max) = thresholds.max_interior_pixels
        && stats.interior_differ > max
    {
        failures.push(format!(
            "{} interior pixels beyond the tolerance {tolerance:.1e} > --max-interior-pixels {max}",
            stats.interior_differ
        ));
    }
    Ok(PairReport {
        a: a.info.index,
        b: b.info.index,
        a_label: a.info.label.clone(),
        b_label: b.info.label.clone(),
        percent: PairPercent {
            agree: stats.percent(stats.agree),
            interior_differ: stats.percent(stats.interior_differ),
            flips: stats.percent(stats.flips),
        },
        heat_scale: default_heat_scale(&stats),
        stats,
        heat_map: None,
        pass: failures.is_empty(),
        failures,
    })
}

/// The heat map scale when none is given: the largest interior difference (so the ramp spans
/// what there is), at least 1e-7.
fn default_heat_scale(s: &DiffStats) -> f32 {
    if s.max_abs_interior.is_finite() {
        s.max_abs_interior.max(1e-7)
    } else {
        1.0
    }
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
    /// The sides, in the order given.
    pub sides: Vec<SideInfo>,
    /// Every pair (i < j), in order.
    pub pairs: Vec<PairReport>,
    /// Whether every pair passes.
    pub pass: bool,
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

/// Builds the report of rendered sides: every pair i < j, B against A.
pub fn build_report(
    scene_name: &str,
    scene: &Scene,
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    renders: &[SideRender],
) -> Result<CompareReport> {
    if renders.len() < 2 {
        return Err(CompareError::TooFewSides(renders.len()));
    }
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(CompareError::Invalid(format!(
            "the tolerance must be a finite number ≥ 0, not {tolerance}"
        )));
    }
    let mut pairs = Vec::new();
    for i in 0..renders.len() {
        for j in i + 1..renders.len() {
            pairs.push(pair_report(
                &renders[i],
                &renders[j],
                tolerance,
                &thresholds,
            )?);
        }
    }
    Ok(CompareReport {
        scene: scene_name.to_string(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        settings: settings.clone(),
        tolerance,
        thresholds,
        sides: renders.iter().map(|r| r.info.clone()).collect(),
        pass: pairs.iter().all(|p| p.pass),
        pairs,
        contact_sheet: None,
        json: None,
    })
}

/// Renders every side (in order; `progress` hears of each before it starts) and builds the
/// report. The first error names its side.
pub fn compare(
    scene_name: &str,
    scene: &Scene,
    sides: &[Side],
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    progress: &mut dyn FnMut(usize, &Side),
) -> Result<(CompareReport, Vec<SideRender>)> {
    if sides.len() < 2 {
        return Err(CompareError::TooFewSides(sides.len()));
    }
    let mut renders = Vec::with_capacity(sides.len());
    for (i, side) in sides.iter().enumerate() {
        progress(i + 1, side);
        renders.push(render_side(i + 1, side, scene, settings)?);
    }
    let report = build_report(scene_name, scene, settings, tolerance, thresholds, &renders)?;
    Ok((report, renders))
}

fn side_of(renders: &[SideRender], index: usize) -> &SideRender {
    renders
        .iter()
        .find(|r| r.info.index == index)
        .expect("every pair's sides are among the renders")
}

/// The difference heat map of a pair ([`diff::difference_image`]: black equal, the heat ramp up
/// to the pair's `heat_scale`, magenta flips).
pub fn heat_map(pair: &PairReport, renders: &[SideRender]) -> Result<RgbImage> {
    let (a, b) = (side_of(renders, pair.a), side_of(renders, pair.b));
    diff::difference_image(&a.frame, &b.frame, pair.heat_scale).map_err(|source| {
        CompareError::Diff {
            a: pair.a,
            b: pair.b,
            source,
        }
    })
}

/// The file name of a pair's heat map: `diff-1-2.png`.
pub fn heat_map_name(pair: &PairReport) -> String {
    format!("diff-{}-{}.png", pair.a, pair.b)
}

fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    Ok(crate::output::write_atomic(path, |tmp| {
        img.save(tmp).map_err(|e| e.to_string())
    })?)
}

/// Writes a heat map per pair, the contact sheet and `compare.json` into `dir` (created if
/// needed); `heat_scale` overrides every pair's scale. Records the files in the report.
pub fn write_outputs(
    report: &mut CompareReport,
    renders: &[SideRender],
    exposure: f32,
    dir: &Path,
    heat_scale: Option<f32>,
) -> Result<()> {
    if let Some(s) = heat_scale
        && !(s > 0.0 && s.is_finite())
    {
        return Err(CompareError::Invalid(format!(
            "--heat-scale must be a finite number > 0, not {s}"
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| crate::output::OutputError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    for pair in &mut report.pairs {
        if let Some(s) = heat_scale {
            pair.heat_scale = s;
        }
        let path = dir.join(heat_map_name(pair));
        save_png(&heat_map(pair, renders)?, &path)?;
        pair.heat_map = Some(path);
    }
    let sheet_path = dir.join("contact-sheet.png");
    save_png(&contact_sheet(report, renders, exposure)?, &sheet_path)?;
    report.contact_sheet = Some(sheet_path);
    let json_path = dir.join("compare.json");
    report.json = Some(json_path.clone());
    let json =
        serde_json::to_string_pretty(report).map_err(|e| crate::output::OutputError::Write {
            path: json_path.clone(),
            message: e.to_string(),
        })?;
    crate::output::write_file_atomic(&json_path, json)?;
    Ok(())
}

/// Cell size of the contact sheet for a frame: small frames are enlarged by a whole factor
/// (pixels stay crisp), large ones shrunk to 512 pixels wide.
fn cell_size(w: u32, h: u32) -> (u32, u32) {
    if w >= 512 {
        let cw = 512;
        (cw, (u64::from(h) * 512 / u64::from(w)).max(1) as u32)
    } else {
        let k = 256u32.div_ceil(w).clamp(1, 8);
        (w * k, h * k)
    }
}

fn fit(img: &RgbImage, (cw, ch): (u32, u32)) -> RgbImage {
    let filter = if cw >= img.width() {
        image::imageops::FilterType::Nearest
    } else {
        image::imageops::FilterType::Triangle
    };
    image::imageops::resize(img, cw, ch, filter)
}

/// Shortens text to about `px` pixels at `size` points (with an ellipsis).
fn clip(text: &str, px: u32, size: u32) -> String {
    let max = ((px as f32) / (size as f32 * 0.52)).max(4.0) as usize;
    if text.chars().count() <= max {
        text.to_string()
    } else {
        let mut s: String = text.chars().take(max - 1).collect();
        s.push('…');
        s
    }
}

/// The contact sheet: the sides' tone-mapped renders in a row, each captioned with its label
/// and device, then every pair's heat map captioned with its metrics.
pub fn contact_sheet(
    report: &CompareReport,
    renders: &[SideRender],
    exposure: f32,
) -> Result<RgbImage> {
    use plotters::prelude::*;
    const GAP: u32 = 8;
    const CAPTION: u32 = 38;
    const FOOTER: u32 = 24;
    let (w, h) = (report.settings.width, report.settings.height);
    let (cw, ch) = cell_size(w, h);
    let cols = renders.len() as u32;
    let pair_rows = (report.pairs.len() as u32).div_ceil(cols);
    let rows = 1 + pair_rows;
    let sw = GAP + cols * (cw + GAP);
    let sh = GAP + rows * (CAPTION + ch + GAP) + FOOTER;
    let mut sheet: RgbImage = ImageBuffer::from_pixel(sw, sh, Rgb([255, 255, 255]));
    let mut captions: Vec<(i32, i32, String, String)> = Vec::new();
    let origin = |slot: u32| {
        let (col, row) = (slot % cols, slot / cols);
        (GAP + col * (cw + GAP), GAP + row * (CAPTION + ch + GAP))
    };
    for (k, r) in renders.iter().enumerate() {
        let (x, y) = origin(k as u32);
        let img = fit(&crate::output::to_rgb8(&r.frame, exposure), (cw, ch));
        image::imageops::replace(&mut sheet, &img, i64::from(x), i64::from(y + CAPTION));
        captions.push((
            x as i32,
            y as i32,
            clip(&format!("{} · {}", r.info.index, r.info.label), cw, 14),
            clip(&r.info.device, cw, 12),
        ));
    }
    for (k, p) in report.pairs.iter().enumerate() {
        let (x, y) = origin(cols + k as u32);
        let img = fit(&heat_map(p, renders)?, (cw, ch));
        image::imageops::replace(&mut sheet, &img, i64::from(x), i64::from(y + CAPTION));
        let s = &p.stats;
        captions.push((
            x as i32,
            y as i32,
            clip(
                &format!(
                    "{} vs {}: {}",
                    p.a,
                    p.b,
                    if p.pass { "pass" } else { "FAIL" }
                ),
                cw,
                14,
            ),
            clip(
                &format!(
                    "RMSE {:.2e} · {} interior · {} flips · scale {:.1e}",
                    s.rmse, s.interior_differ, s.flips, p.heat_scale
                ),
                cw,
                12,
            ),
        ));
    }
    super::plot::ensure_font();
    let footer = format!(
        "{} · {}x{} · tolerance {:.1e} · heat maps: black equal, ramp up to the scale, magenta = hit/miss or material flip",
        report.scene, w, h, report.tolerance
    );
    let mut buf = sheet.into_raw();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (sw, sh)).into_drawing_area();
        let title = (super::plot::FAMILY, 14).into_font().color(&BLACK);
        let small = (super::plot::FAMILY, 12)
            .into_font()
            .color(&RGBColor(70, 70, 70));
        let draw = |t: &str, pos: (i32, i32), style: &TextStyle| {
            root.draw(&Text::new(t.to_string(), pos, style.clone()))
                .map_err(|e| CompareError::Invalid(format!("drawing the contact sheet: {e}")))
        };
        for (x, y, line1, line2) in &captions {
            draw(line1, (*x, *y + 2), &title)?;
            draw(line2, (*x, *y + 20), &small)?;
        }
        draw(
            &clip(&footer, sw - 2 * GAP, 12),
            (GAP as i32, (sh - FOOTER + 4) as i32),
            &small,
        )?;
        root.present()
            .map_err(|e| CompareError::Invalid(format!("drawing the contact sheet: {e}")))?;
    }
    Ok(ImageBuffer::from_raw(sw, sh, buf).expect("the buffer holds the sheet"))
}

fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".into()
    } else if v.is_finite() {
        format!("{v:.2e}")
    } else {
        "∞".into()
    }
}

/// A percentage with enough digits to tell a handful of pixels from none (or from all).
fn pct(v: f64) -> String {
    if v == 0.0 || v == 100.0 {
        format!("{v:.0} %")
    } else if !(0.01..=99.99).contains(&v) {
        format!("{v:.4} %")
    } else {
        format!("{v:.2} %")
    }
}

fn pad(s: &str, n: usize) -> String {
    let len = s.chars().count();
    if len >= n {
        s.to_string()
    } else {
        format!("{s}{}", " ".repeat(n - len))
    }
}

/// Renders rows as left-aligned columns separated by two spaces.
fn columns(rows: &[Vec<String>]) -> String {
    let n = rows.iter().map(Vec::len).max().unwrap_or(0);
    let widths: Vec<usize> = (0..n)
        .map(|c| {
            rows.iter()
                .filter_map(|r| r.get(c))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let mut out = String::new();
    for r in rows {
        let cells: Vec<String> = r
            .iter()
            .enumerate()
            .map(|(c, s)| {
                if c + 1 == r.len() {
                    s.clone()
                } else {
                    pad(s, widths[c])
                }
            })
            .collect();
        out.push_str("  ");
        out.push_str(cells.join("  ").trim_end());
        out.push('\n');
    }
    out
}

/// The printed table: the sides (device, driver, version, process, time), then one row per
/// pair with every metric, then each pair's worst pixel and failures.
pub fn table(report: &CompareReport) -> String {
    let s = &report.settings;
    let mut out = format!(
        "{} at {}x{}, {} (Vulkan sides: {} kernel, workgroup {}x{}, tile {}x{}), scene hash {}\n\nsides\n",
        report.scene,
        s.width,
        s.height,
        s.precision,
        match s.kernel {
            KernelChoice::Specialised => "specialised",
            KernelChoice::AllFeatures => "all-features",
        },
        s.workgroup[0],
        s.workgroup[1],
        s.tile[0],
        s.tile[1],
        report.scene_hash
    );
    let mut rows = vec![
        [
            "#", "label", "backend", "device", "driver", "version", "api", "subgroup", "process",
            "time",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for i in &report.sides {
        rows.push(vec![
            i.index.to_string(),
            i.label.clone(),
            format!("{} {}", i.backend, i.precision),
            i.device.clone(),
            format!("{} {}", i.driver, i.driver_info).trim().to_string(),
            i.driver_version.clone(),
            if i.api_version.is_empty() {
                "-".into()
            } else {
                i.api_version.clone()
            },
            if i.subgroup_size == 0 {
                "-".into()
            } else {
                i.subgroup_size.to_string()
            },
            match i.child_pid {
                Some(pid) => {
                    let env: Vec<String> = i
                        .env
                        .iter()
                        .filter(|(k, _)| k != "VK_ICD_FILENAMES" && k != "VK_DRIVER_FILES")
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect();
                    format!("child {pid} {}", env.join(" "))
                        .trim_end()
                        .to_string()
                }
                None => "this".into(),
            },
            format!("{:.3} s", i.wall_s),
        ]);
    }
    out.push_str(&columns(&rows));
    for i in report.sides.iter().filter(|i| i.backend == "vulkan") {
        let note = crate::render::workgroup_note(&i.device_type, i.subgroup_size, s.workgroup);
        if let Some(note) = note {
            out.push_str(&format!("note: side {} '{}': {note}\n", i.index, i.label));
        }
    }
    out.push_str(&format!(
        "\npairs (B against A; interior tolerance {:.1e} per linear RGB channel)\n",
        report.tolerance
    ));
    let mut rows = vec![
        [
            "A-B",
            "max|Δ|",
            "RMSE",
            "PSNR dB",
            "agree",
            "interior differ",
            "flip",
            "depth ulps max/mean",
            "steps differ (max, mean)",
            "result",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for p in &report.pairs {
        let d = &p.stats;
        rows.push(vec![
            format!("{}-{}", p.a, p.b),
            sci(f64::from(d.max_abs)),
            sci(d.rmse),
            if d.psnr.is_finite() {
                format!("{:.1}", d.psnr)
            } else {
                "∞".into()
            },
            format!("{} ({})", d.agree, pct(p.percent.agree)),
            format!("{} ({})", d.interior_differ, pct(p.percent.interior_differ)),
            format!("{} ({})", d.flips, pct(p.percent.flips)),
            format!("{} / {:.2}", d.max_depth_ulps, d.mean_depth_ulps),
            format!(
                "{} ({}, {:.3})",
                d.step_differ, d.max_step_diff, d.mean_step_diff
            ),
            if p.pass { "pass" } else { "FAIL" }.into(),
        ]);
    }
    out.push_str(&columns(&rows));
    out.push('\n');
    for p in &report.pairs {
        let d = &p.stats;
        let worst = match d.worst {
            Some(w) => format!(
                "worst pixel ({}, {}): {} [{:.6}, {:.6}, {:.6}] vs {} [{:.6}, {:.6}, {:.6}]",
                w.x, w.y, p.a_label, w.a[0], w.a[1], w.a[2], p.b_label, w.b[0], w.b[1], w.b[2]
            ),
            None => "identical colours".into(),
        };
        let region = d
            .region
            .map(|r| {
                format!(
                    "; differences within {}x{} at ({}, {})",
                    r.width, r.height, r.x, r.y
                )
            })
            .unwrap_or_default();
        let map = p
            .heat_map
            .as_ref()
            .map(|m| format!("; heat map {} (scale {:.1e})", m.display(), p.heat_scale))
            .unwrap_or_default();
        out.push_str(&format!(
            "  {}-{} {} vs {}: {worst}{region}{map}\n",
            p.a, p.b, p.a_label, p.b_label
        ));
        for f in &p.failures {
            out.push_str(&format!("      FAIL: {f}\n"));
        }
    }
    for line in report.unclean_sides() {
        out.push_str(&format!("  {line}\n"));
    }
    out.push_str(&format!(
        "\n{}\n",
        if report.pass {
            "PASS: every pair is within the thresholds"
        } else {
            "FAIL: some pairs exceed the thresholds or have pixels a side did not compute"
        }
    ));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_parse() {
        let s: Side = "cpu:f64".parse().unwrap();
        assert_eq!(
            s.target,
            Target::Cpu {
                precision: Some(Precision::F64)
            }
        );
        assert_eq!(s.label, "cpu:f64");
        assert!(!s.in_child());
        let s: Side = "gpu0=vulkan:0".parse().unwrap();
        assert_eq!((s.label.as_str(), s.spec.as_str()), ("gpu0", "vulkan:0"));
        let s: Side = "icd:/x/lvp_icd.x86_64.json".parse().unwrap();
        assert_eq!(s.label, "icd:lvp_icd.x86_64.json");
        assert_eq!(s.target, Target::Vulkan { device: None });
        assert!(s.in_child());
        assert_eq!(
            s.child_env(),
            [
                ("VK_DRIVER_FILES".into(), "/x/lvp_icd.x86_64.json".into()),
                ("VK_ICD_FILENAMES".into(), "/x/lvp_icd.x86_64.json".into())
            ]
        );
        let s: Side = "icd:/a:b/x.JSON:llvm".parse().unwrap();
        assert_eq!(s.icd.as_deref(), Some(Path::new("/a:b/x.JSON")));
        assert_eq!(
            s.target,
            Target::Vulkan {
                device: Some("llvm".into())
            }
        );
        let s: Side = "env:A=1,B_2=x:icd:/m.json".parse().unwrap();
        assert_eq!(s.env.len(), 2);
        assert_eq!(s.child_env().len(), 4);
        assert_eq!(s.label, "env:A=1,B_2=x:icd:/m.json");
        let s: Side = "env:RAYON_NUM_THREADS=1:cpu".parse().unwrap();
        assert_eq!(s.target.spec(), "cpu");
        for bad in [
            "",
            "gpu",
            "cpu:f16",
            "vulkan:",
            "icd:",
            "env:A=1",
            "env:1A=2:cpu",
            "env:A:cpu",
            "=cpu",
        ] {
            let e = bad.parse::<Side>().unwrap_err().to_string();
            assert!(e.starts_with(&format!("--side '{bad}'")), "{bad}: {e}");
        }
    }

    #[test]
    fn failing_thresholds_are_named() {
        let a = SideRender::from_frame(1, "a", Frame::new(4, 3));
        let mut fb = Frame::new(4, 3);
        fb.color[5] = [0.5, 0.0, 0.0, 0.0];
        let b = SideRender::from_frame(2, "b", fb);
        let t = Thresholds {
            max_rmse: Some(1e-3),
            max_interior_pixels: Some(0),
        };
        let p = pair_report(&a, &b, 1e-4, &t).unwrap();
        assert!(!p.pass);
        assert_eq!(p.failures.len(), 2, "{:?}", p.failures);
        assert!(p.failures[0].contains("--max-rmse"));
        assert!(p.failures[1].contains("--max-interior-pixels 0"));
        let loose = Thresholds {
            max_rmse: Some(1.0),
            max_interior_pixels: Some(1),
        };
        assert!(pair_report(&a, &b, 1e-4, &loose).unwrap().pass);
        assert!((p.percent.interior_differ - 100.0 / 12.0).abs() < 1e-9);
    }

    #[test]
    fn validation_problems_and_leaks_make_a_side_unclean() {
        let mut a = SideRender::from_frame(1, "a", Frame::new(2, 2));
        let b = SideRender::from_frame(2, "b", Frame::new(2, 2));
        let s = CompareSettings::default();
        let scene = Scene::seed();
        let clean = build_report(
            "s",
            &scene,
            &s,
            0.0,
            Thresholds::default(),
            &[a.clone(), b.clone()],
        );
        assert!(clean.unwrap().unclean_sides().is_empty());
        a.info.validation = Some(ValidationSummary {
            messages: 3,
            problems: vec!["[Error validation] VUID-x: bad".into()],
        });
        a.info.teardown_clean = Some(false);
        let r = build_report("s", &scene, &s, 0.0, Thresholds::default(), &[a, b]).unwrap();
        let lines = r.unclean_sides();
        assert_eq!(lines.len(), 2, "{lines:?}");
        assert!(
            lines[0].starts_with("side 1 'a': the validation layer reported 1")
                && lines[0].contains("VUID-x")
        );
        assert!(lines[1].contains("leaked"));
        assert!(table(&r).contains("VUID-x"));
    }
}
