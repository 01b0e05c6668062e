//! The `stability` report: the stiff and extreme scenes of `scenes/stiff/` and `scenes/extreme/`
//! rendered on the GPU (f32, f64) and the CPU (f32, f64), each render measured against the CPU
//! f64 render (the reference):
//!
//! - **NaN/Inf**: colour channels that are not finite;
//! - **holes**: pixels the reference hits and the render misses, inside the reference's coverage
//!   (all eight neighbours hit in the reference); misses on the reference's silhouette are
//!   counted apart as **edge misses** (a last-bit difference can flip a silhouette pixel), and
//!   pixels the render hits where the reference misses as **ghosts**;
//! - **out of steps**: rays that ran out of marching steps;
//! - **overshoots**: rays with a step that landed inside a surface (scaled distance below
//!   `-epsilon(t)` after a step), counted by the CPU marcher
//!   ([`crate::cpu::Shader::march_diagnostic`]) and by the diagnostic GPU kernel
//!   ([`crate::codegen::Kernel::with_diagnostics`]), which mirror each other;
//! - **fallbacks**: hits whose normal estimate was degenerate and fell back to the reversed ray;
//! - the interior colour and depth error against the reference (the far-distance error of f32);
//! - **GPU against CPU** agreement in each precision, with the bounds of `tests/gpu_vs_cpu.rs`.
//!
//! Cases whose Lipschitz bound exceeds 1 are also rendered with Lipschitz handling off (CPU and
//! GPU, f32), which shows what the handling prevents. [`StabilityReport::table`] prints the
//! report, [`StabilityReport::to_json`] writes it.
//!
//! The [`trig_study`] renders a twisted column whose angles reach far beyond [−π, π] with a
//! model of the least accurate conformant device (sin/cos only good on [−π, π]), with and
//! without the range reduction of [`crate::cpu::trig`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::Precision;
use crate::codegen::{self, Variant};
use crate::cpu::diagnostic::{Diagnostics, render_with_diagnostics};
use crate::diff::{self, DiffStats};
use crate::frame::{Frame, Outcome};
use crate::gpu::{self, DispatchConfig};
use crate::render::VulkanRenderer;
use crate::scene::numerics::{self, Epsilons, Warning};
use crate::scene::{Scene, SceneError};

/// Errors of the stability report.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    /// A case's scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A kernel could not be generated or compiled.
    #[error("{case}: {source}")]
    Codegen {
        /// The case.
        case: String,
        /// The cause.
        #[source]
        source: Box<codegen::CodegenError>,
    },
    /// The Vulkan device failed.
    #[error("{case}: {source}")]
    Gpu {
        /// The case.
        case: String,
        /// The cause.
        #[source]
        source: Box<gpu::GpuError>,
    },
    /// The device cannot run a precision.
    #[error("device '{device}' cannot render {case} in f64: it lacks shaderFloat64")]
    NoFloat64 {
        /// The device.
        device: String,
        /// The case.
        case: String,
    },
    /// A folder of cases could not be read or held none.
    #[error("{path}: {message}")]
    Suite {
        /// The folder.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// The frames of a comparison differ in size (a bug).
    #[error(transparent)]
    Diff(#[from] diff::DiffError),
}

/// Result of the stability report.
pub type Result<T, E = StabilityError> = std::result::Result<T, E>;

/// The shipped suite, embedded so that `sdfmarch stability` runs anywhere: (group, name, RON).
/// `tests/stability.rs` checks that it lists exactly the files of `scenes/stiff/` and
/// `scenes/extreme/`.
pub const SUITE: &[(&str, &str, &str)] = &[
    ("stiff", "bend", include_str!("../../scenes/stiff/bend.ron")),
    (
        "stiff",
        "edges_corners",
        include_str!("../../scenes/stiff/edges_corners.ron"),
    ),
    (
        "stiff",
        "noise",
        include_str!("../../scenes/stiff/noise.ron"),
    ),
    (
        "stiff",
        "onion_thin",
        include_str!("../../scenes/stiff/onion_thin.ron"),
    ),
    (
        "stiff",
        "smooth_k_large",
        include_str!("../../scenes/stiff/smooth_k_large.ron"),
    ),
    (
        "stiff",
        "smooth_k_small",
        include_str!("../../scenes/stiff/smooth_k_small.ron"),
    ),
    (
        "stiff",
        "twist_l2",
        include_str!("../../scenes/stiff/twist_l2.ron"),
    ),
    (
        "stiff",
        "twist_l20",
        include_str!("../../scenes/stiff/twist_l20.ron"),
    ),
    (
        "stiff",
        "twist_l5",
        include_str!("../../scenes/stiff/twist_l5.ron"),
    ),
    (
        "extreme",
        "far_1e3",
        include_str!("../../scenes/extreme/far_1e3.ron"),
    ),
    (
        "extreme",
        "far_1e4",
        include_str!("../../scenes/extreme/far_1e4.ron"),
    ),
    (
        "extreme",
        "far_1e5",
        include_str!("../../scenes/extreme/far_1e5.ron"),
    ),
    (
        "extreme",
        "grazing_plane",
        include_str!("../../scenes/extreme/grazing_plane.ron"),
    ),
    (
        "extreme",
        "huge_1e5_surface",
        include_str!("../../scenes/extreme/huge_1e5_surface.ron"),
    ),
    (
        "extreme",
        "huge_1e5_whole",
        include_str!("../../scenes/extreme/huge_1e5_whole.ron"),
    ),
    (
        "extreme",
        "inside_solid",
        include_str!("../../scenes/extreme/inside_solid.ron"),
    ),
    (
        "extreme",
        "subpixel",
        include_str!("../../scenes/extreme/subpixel.ron"),
    ),
    (
        "extreme",
        "tiny_1e-4",
        include_str!("../../scenes/extreme/tiny_1e-4.ron"),
    ),
    (
        "extreme",
        "twist_tall_column",
        include_str!("../../scenes/extreme/twist_tall_column.ron"),
    ),
];

/// One case of the suite.
#[derive(Debug, Clone)]
pub struct Case {
    /// `stiff` or `extreme` (or the folder name for other suites).
    pub group: String,
    /// The file stem.
    pub name: String,
    /// The scene.
    pub scene: Scene,
}

impl Case {
    /// `group/name`.
    pub fn id(&self) -> String {
        format!("{}/{}", self.group, self.name)
    }
}

/// The shipped suite ([`SUITE`]), parsed.
pub fn builtin_suite() -> Result<Vec<Case>> {
    SUITE
        .iter()
        .map(|(group, name, text)| {
            let file = format!("scenes/{group}/{name}.ron");
            Ok(Case {
                group: group.to_string(),
                name: name.to_string(),
                scene: Scene::from_ron_str(text, &file)?,
            })
        })
        .collect()
}

/// The cases of a folder: every `*.ron` file in it (group = the folder's name), or, when it has
/// none, in each of its `stiff/` and `extreme/` subfolders. Sorted by group and name.
pub fn suite_in(dir: &Path) -> Result<Vec<Case>> {
    let read = |d: &Path| -> Result<Vec<Case>> {
        let entries = std::fs::read_dir(d).map_err(|e| StabilityError::Suite {
            path: d.to_path_buf(),
            message: format!("cannot read the folder: {e}"),
        })?;
        let mut paths: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|x| x == "ron"))
            .collect();
        paths.sort();
        let group = d
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        paths
            .iter()
            .map(|p| {
                Ok(Case {
                    group: group.clone(),
                    name: p
                        .file_stem()
                        .map(|s| s.to_string_lossy().to_string())
                        .unwrap_or_default(),
                    scene: Scene::from_ron_file(p)?,
                })
            })
            .collect()
    };
    let mut cases = read(dir)?;
    if cases.is_empty() {
        for sub in ["stiff", "extreme"] {
            let d = dir.join(sub);
            if d.is_dir() {
                cases.extend(read(&d)?);
            }
        }
    }
    if cases.is_empty() {
        return Err(StabilityError::Suite {
            path: dir.to_path_buf(),
            message: "no .ron scene files here or in its stiff/ and extreme/ subfolders".into(),
        });
    }
    Ok(cases)
}

/// What to render.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Options {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Also render cases whose Lipschitz bound exceeds 1 with Lipschitz handling off.
    pub lipschitz_off: bool,
    /// Workgroup size of the GPU renders.
    pub workgroup: [u32; 2],
}

impl Default for Options {
    /// 97×61 (the size the suite's epsilons are chosen for), Lipschitz-off runs on, 8×8.
    fn default() -> Self {
        Options {
            width: 97,
            height: 61,
            lipschitz_off: true,
            workgroup: [8, 8],
        }
    }
}

/// Where a render ran.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// The CPU reference.
    Cpu,
    /// The Vulkan device.
    Gpu,
}

/// One render of a case, measured against the reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunStats {
    /// `gpu f32`, `cpu f64 (ref)`, `cpu f32 L-off`, …
    pub label: String,
    /// Backend.
    pub backend: Backend,
    /// Precision.
    pub precision: Precision,
    /// Lipschitz handling on.
    pub lipschitz: bool,
    /// Colour channels that are NaN or infinite.
    pub non_finite: usize,
    /// Pixels the reference hits inside its coverage and this render misses.
    pub holes: usize,
    /// Pixels the reference hits on its silhouette and this render misses.
    pub edge_misses: usize,
    /// Pixels this render hits and the reference misses.
    pub ghosts: usize,
    /// Rays that ran out of steps.
    pub out_of_steps: usize,
    /// Rays with at least one overshooting step.
    pub overshoot_rays: usize,
    /// Overshooting steps over all rays.
    pub overshoot_steps: u64,
    /// Hits whose normal fell back to the reversed ray direction.
    pub normal_fallbacks: usize,
    /// Hits.
    pub hits: usize,
    /// Mean marching steps per ray.
    pub mean_steps: f64,
    /// Most steps of a ray.
    pub max_steps: u32,
    /// Largest linear RGB difference from the reference where both hit the same material or
    /// both missed.
    pub max_abs_vs_ref: f32,
    /// RMSE of linear RGB against the reference over all pixels.
    pub rmse_vs_ref: f64,
    /// Largest relative depth difference from the reference where both hit the same material.
    pub max_rel_depth_vs_ref: f64,
    /// Wall time of the render in milliseconds.
    pub wall_ms: f64,
}

/// GPU against CPU in one precision.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Agreement {
    /// Precision.
    pub precision: Precision,
    /// Lipschitz handling on.
    pub lipschitz: bool,
    /// Largest interior linear RGB difference.
    pub max_abs_interior: f32,
    /// Pixels whose hit/miss state or material differs.
    pub flips: usize,
    /// Flips away from any edge.
    pub flips_off_edge: usize,
    /// Bit-identical pixels.
    pub identical: usize,
    /// Pixels.
    pub pixels: usize,
    /// GPU minus CPU overshooting rays (the diagnostics of both backends).
    pub overshoot_rays_diff: i64,
    /// True within the bounds of `tests/gpu_vs_cpu.rs` ([`AgreementBounds`]).
    pub within_bounds: bool,
}

/// The bounds of a backend comparison (those of `tests/gpu_vs_cpu.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AgreementBounds {
    /// Max abs linear RGB difference on interior pixels.
    pub interior: f32,
    /// Most flips as a percentage of the pixels.
    pub flip_percent: f64,
    /// Flips allowed regardless of size.
    pub min_flips: usize,
}

impl AgreementBounds {
    /// The bounds of a precision: f32 2e-4 interior and 0.05 % (at least 2) flips, all at an edge;
    /// f64 1e-6 and no flips.
    pub fn of(precision: Precision) -> AgreementBounds {
        match precision {
            Precision::F32 => AgreementBounds {
                interior: 2e-4,
                flip_percent: 0.05,
                min_flips: 2,
            },
            Precision::F64 => AgreementBounds {
                interior: 1e-6,
                flip_percent: 0.0,
                min_flips: 0,
            },
        }
    }
    /// True when a comparison is within the bounds.
    pub fn accept(&self, d: &DiffStats) -> bool {
        let allowed = self
            .min_flips
            .max((d.pixels() as f64 * self.flip_percent / 100.0) as usize);
        d.interior_differ == 0 && d.flips <= allowed && d.flips_off_edge == 0
    }
}

/// The report of one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseReport {
    /// `stiff` or `extreme`.
    pub group: String,
    /// The case name.
    pub name: String,
    /// The scene's Lipschitz bound.
    pub lipschitz: f64,
    /// The magnitude of the coordinates the march computes with ([`numerics::coordinate_scale`]).
    pub coordinate_scale: f64,
    /// The hit epsilons in f32 ([`numerics::effective_epsilons`]).
    pub epsilons_f32: Epsilons,
    /// The hit epsilons in f64.
    pub epsilons_f64: Epsilons,
    /// The warnings `sdfmarch info` prints for the scene.
    pub warnings: Vec<Warning>,
    /// The renders; the first is the reference (CPU f64).
    pub runs: Vec<RunStats>,
    /// GPU against CPU, per precision (and Lipschitz-off f32), when a device was used.
    pub agreement: Vec<Agreement>,
}

impl CaseReport {
    /// `group/name`.
    pub fn id(&self) -> String {
        format!("{}/{}", self.group, self.name)
    }
    /// The run of a label.
    pub fn run(&self, label: &str) -> Option<&RunStats> {
        self.runs.iter().find(|r| r.label == label)
    }
    /// The agreement of a precision (Lipschitz handling on or off).
    pub fn agreement_of(&self, precision: Precision, lipschitz: bool) -> Option<&Agreement> {
        self.agreement
            .iter()
            .find(|a| a.precision == precision && a.lipschitz == lipschitz)
    }
}

/// The whole report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityReport {
    /// The Vulkan device, or `None` when only the CPU ran.
    pub device: Option<String>,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Per case.
    pub cases: Vec<CaseReport>,
    /// The trig study, when a device ran and the suite has the tall twisted column.
    pub trig: Option<TrigStudy>,
}

/// The name of the case the [`trig_study`] uses.
pub const TRIG_CASE: &str = "twist_tall_column";

/// One kernel of the [`trig_study`] against the CPU f32 reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrigRow {
    /// `driver` (the device's sin/cos) or `spec-minimum` (the model of the least accurate
    /// conformant device, [`codegen::Kernel::with_spec_minimum_trig`]).
    pub trig: String,
    /// Angles range-reduced before sin/cos (the shipped kernels) or not
    /// ([`codegen::Kernel::without_trig_reduction`]).
    pub reduced: bool,
    /// Largest interior linear RGB difference from the CPU.
    pub max_abs_interior: f32,
    /// RMSE from the CPU.
    pub rmse: f64,
    /// Pixels whose hit/miss state or material differs from the CPU.
    pub flips: usize,
    /// Colour channels that are not finite.
    pub non_finite: usize,
    /// Within the bounds of the row: for the driver's sin/cos those of `tests/gpu_vs_cpu.rs`
    /// (f32); for the spec-minimum model the f32 flip bound and [`SPEC_MIN_INTERIOR`] (its
    /// sin/cos are only good to ~2⁻¹¹, which moves normals and so colours by up to ~1e-2).
    pub within_bounds: bool,
}

/// The interior bound of the spec-minimum rows of the [`trig_study`] (measured on lavapipe with
/// reduced angles: 8.9e-3).
pub const SPEC_MIN_INTERIOR: f32 = 0.05;

/// GPU f32 renders of a twisted column whose angles reach far beyond [−π, π], with the driver's
/// sin/cos and with the spec-minimum model, each with and without the range reduction, against
/// the CPU f32 render.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrigStudy {
    /// The case.
    pub case: String,
    /// The largest angle the warps pass to sin/cos before reduction
    /// ([`numerics::max_trig_angle`]).
    pub max_angle: f64,
    /// One row per kernel.
    pub rows: Vec<TrigRow>,
}

impl TrigStudy {
    /// The study as text lines.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "trig study: {} on the GPU in f32 against the CPU f32; angles reach {:.0} rad before reduction",
            self.case, self.max_angle
        );
        let _ = writeln!(
            o,
            "  {:<14} {:<9} {:>9} {:>9} {:>6} {:>7}  result",
            "sin/cos", "reduced", "max|Δ|", "RMSE", "flips", "NaN/Inf"
        );
        for r in &self.rows {
            let _ = writeln!(
                o,
                "  {:<14} {:<9} {:>9} {:>9} {:>6} {:>7}  {}",
                r.trig,
                if r.reduced { "yes" } else { "no" },
                sci(f64::from(r.max_abs_interior)),
                sci(r.rmse),
                r.flips,
                r.non_finite,
                if r.within_bounds { "agree" } else { "DISAGREE" }
            );
        }
        o
    }
}

/// Runs the trig study on a case (normally [`TRIG_CASE`]).
pub fn trig_study(case: &Case, options: &Options, renderer: &VulkanRenderer) -> Result<TrigStudy> {
    let (w, h) = (options.width, options.height);
    let scene = &case.scene;
    let (cpu, _) = render_with_diagnostics(scene, w, h, Precision::F32);
    let bounds = AgreementBounds::of(Precision::F32);
    let mut rows = Vec::new();
    for spec_min in [false, true] {
        for reduced in [true, false] {
            let (frame, _) = render_gpu_with_diagnostics(
                renderer,
                scene,
                w,
                h,
                Precision::F32,
                options.workgroup,
                |k| {
                    let k = if spec_min {
                        k.with_spec_minimum_trig()
                    } else {
                        k
                    };
                    if reduced {
                        k
                    } else {
                        k.without_trig_reduction()
                    }
                },
            )
            .map_err(|e| match e {
                StabilityError::Codegen { source, .. } => StabilityError::Codegen {
                    case: case.id(),
                    source,
                },
                StabilityError::Gpu { source, .. } => StabilityError::Gpu {
                    case: case.id(),
                    source,
                },
                other => other,
            })?;
            let bounds = if spec_min {
                AgreementBounds {
                    interior: SPEC_MIN_INTERIOR,
                    ..bounds
                }
            } else {
                bounds
            };
            let d = diff::diff(&cpu, &frame, bounds.interior)?;
            rows.push(TrigRow {
                trig: if spec_min { "spec-minimum" } else { "driver" }.to_string(),
                reduced,
                max_abs_interior: d.max_abs_interior,
                rmse: d.rmse,
                flips: d.flips,
                non_finite: frame.non_finite_count(),
                within_bounds: bounds.accept(&d) && frame.non_finite_count() == 0,
            });
        }
    }
    let analysis = scene.analyse();
    Ok(TrigStudy {
        case: case.id(),
        max_angle: numerics::max_trig_angle(scene, &analysis),
        rows,
    })
}

/// Labels of the runs.
pub mod label {
    /// The reference.
    pub const REFERENCE: &str = "cpu f64 (ref)";
    /// CPU f32.
    pub const CPU_F32: &str = "cpu f32";
    /// GPU f32.
    pub const GPU_F32: &str = "gpu f32";
    /// GPU f64.
    pub const GPU_F64: &str = "gpu f64";
    /// CPU f32 with Lipschitz handling off.
    pub const CPU_F32_LOFF: &str = "cpu f32 L-off";
    /// GPU f32 with Lipschitz handling off.
    pub const GPU_F32_LOFF: &str = "gpu f32 L-off";
}

/// Reads the diagnostics that [`codegen::Kernel::with_diagnostics`] kernels write to the alpha
/// channel (`2 · overshoots + normal_fallback`) and restores the frame's alpha (1 on a hit).
pub fn decode_gpu_diagnostics(frame: &mut Frame) -> Diagnostics {
    let mut diag = Diagnostics::new(frame.len());
    for i in 0..frame.len() {
        let code = frame.color[i][3];
        let code = if code.is_finite() && code >= 0.0 {
            code as u32
        } else {
            0
        };
        diag.overshoots[i] = code / 2;
        diag.normal_fallback[i] = code % 2 == 1;
        frame.color[i][3] = if frame.outcome[i] == Outcome::Hit {
            1.0
        } else {
            0.0
        };
    }
    diag
}

/// Renders a scene with its diagnostic kernel ([`codegen::Kernel::with_diagnostics`]) on the
/// renderer's device and returns the frame (alpha restored) and the diagnostics. `transform`
/// may change the kernel further (the [`trig_study`] uses it); pass `|k| k` for none.
pub fn render_gpu_with_diagnostics(
    renderer: &VulkanRenderer,
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    workgroup: [u32; 2],
    transform: impl FnOnce(codegen::Kernel) -> codegen::Kernel,
) -> Result<(Frame, Diagnostics)> {
    let ctx = renderer.context();
    let case = "scene".to_string();
    if precision == Precision::F64 && !ctx.info().shader_float64 {
        return Err(StabilityError::NoFloat64 {
            device: ctx.info().name.clone(),
            case,
        });
    }
    let analysis = scene.analyse();
    let kernel = transform(
        codegen::generate(scene, &analysis, precision, Variant::Specialised).with_diagnostics(),
    );
    let words = codegen::compile(&kernel).map_err(|source| StabilityError::Codegen {
        case: case.clone(),
        source: Box::new(source),
    })?;
    let gpu_err = |source| StabilityError::Gpu {
        case: case.clone(),
        source: Box::new(source),
    };
    let k = ctx.pipeline(&words, workgroup).map_err(gpu_err)?;
    let config = DispatchConfig {
        flags: codegen::runtime_flags(&analysis, scene),
        ..DispatchConfig::default()
    };
    let out = ctx
        .render(&k, width, height, &config, &mut |_, _| {})
        .map_err(gpu_err)?;
    drop(k);
    let mut frame = out.to_frame();
    let diag = decode_gpu_diagnostics(&mut frame);
    Ok((frame, diag))
}

/// True when every in-image neighbour of pixel i (8-neighbourhood) is a hit in `f`.
fn inside_coverage(f: &Frame, i: usize) -> bool {
    let (w, h) = (i64::from(f.width), i64::from(f.height));
    let (x, y) = ((i as i64) % w, (i as i64) / w);
    for dy in -1..=1 {
        for dx in -1..=1 {
            let (nx, ny) = (x + dx, y + dy);
            if nx < 0 || ny < 0 || nx >= w || ny >= h {
                continue;
            }
            if !f.is_hit((ny * w + nx) as usize) {
                return false;
            }
        }
    }
    true
}

/// Measures one render against the reference.
#[allow(clippy::too_many_arguments)]
pub fn run_stats(
    label: &str,
    backend: Backend,
    precision: Precision,
    lipschitz: bool,
    frame: &Frame,
    diag: &Diagnostics,
    reference: &Frame,
    wall_ms: f64,
) -> Result<RunStats> {
    let d = diff::diff(reference, frame, 0.0)?;
    let (mut holes, mut edge_misses, mut ghosts) = (0, 0, 0);
    let mut max_rel_depth = 0.0f64;
    for i in 0..frame.len() {
        match (reference.is_hit(i), frame.is_hit(i)) {
            (true, false) => {
                if inside_coverage(reference, i) {
                    holes += 1;
                } else {
                    edge_misses += 1;
                }
            }
            (false, true) => ghosts += 1,
            (true, true) if reference.material[i] == frame.material[i] => {
                let (a, b) = (f64::from(reference.depth[i]), f64::from(frame.depth[i]));
                let rel = (a - b).abs() / a.abs().max(f64::MIN_POSITIVE);
                max_rel_depth = max_rel_depth.max(if rel.is_nan() { f64::INFINITY } else { rel });
            }
            _ => {}
        }
    }
    let [hits, _, out_of_steps, _] = frame.outcome_counts();
    Ok(RunStats {
        label: label.to_string(),
        backend,
        precision,
        lipschitz,
        non_finite: frame.non_finite_count(),
        holes,
        edge_misses,
        ghosts,
        out_of_steps,
        overshoot_rays: diag.overshooting_pixels(),
        overshoot_steps: diag.overshoot_steps(),
        normal_fallbacks: diag.fallback_pixels(),
        hits,
        mean_steps: frame.mean_steps(),
        max_steps: frame.steps.iter().copied().max().unwrap_or(0),
        max_abs_vs_ref: d.max_abs_interior,
        rmse_vs_ref: d.rmse,
        max_rel_depth_vs_ref: max_rel_depth,
        wall_ms,
    })
}

fn agreement(
    precision: Precision,
    lipschitz: bool,
    cpu: &(Frame, Diagnostics),
    gpu: &(Frame, Diagnostics),
) -> Result<Agreement> {
    let bounds = AgreementBounds::of(precision);
    let d = diff::diff(&cpu.0, &gpu.0, bounds.interior)?;
    Ok(Agreement {
        precision,
        lipschitz,
        max_abs_interior: d.max_abs_interior,
        flips: d.flips,
        flips_off_edge: d.flips_off_edge,
        identical: d.identical,
        pixels: d.pixels(),
        overshoot_rays_diff: gpu.1.overshooting_pixels() as i64
            - cpu.1.overshooting_pixels() as i64,
        within_bounds: bounds.accept(&d) && gpu.0.non_finite_count() == 0,
    })
}

/// Runs one case: the CPU f64 reference, CPU f32, and with a renderer GPU f32 and f64; with
/// [`Options::lipschitz_off`] and a Lipschitz bound above 1, CPU (and GPU) f32 with Lipschitz
/// handling off.
pub fn run_case(
    case: &Case,
    options: &Options,
    renderer: Option<&VulkanRenderer>,
) -> Result<CaseReport> {
    let (w, h) = (options.width, options.height);
    let scene = &case.scene;
    let analysis = scene.analyse();
    let timed_cpu = |s: &Scene, p| {
        let start = Instant::now();
        let r = render_with_diagnostics(s, w, h, p);
        (r, start.elapsed().as_secs_f64() * 1e3)
    };
    let with_case = |e: StabilityError| match e {
        StabilityError::Codegen { source, .. } => StabilityError::Codegen {
            case: case.id(),
            source,
        },
        StabilityError::Gpu { source, .. } => StabilityError::Gpu {
            case: case.id(),
            source,
        },
        StabilityError::NoFloat64 { device, .. } => StabilityError::NoFloat64 {
            device,
            case: case.id(),
        },
        other => other,
    };
    let timed_gpu = |r: &VulkanRenderer, s: &Scene, p| -> Result<_> {
        let start = Instant::now();
        let out = render_gpu_with_diagnostics(r, s, w, h, p, options.workgroup, |k| k)
            .map_err(with_case)?;
        Ok((out, start.elapsed().as_secs_f64() * 1e3))
    };

    let (reference, ref_ms) = timed_cpu(scene, Precision::F64);
    let mut runs = Vec::new();
    let mut agreements = Vec::new();
    let push = |label: &str, backend, p, lipschitz, r: &(Frame, Diagnostics), ms| {
        run_stats(label, backend, p, lipschitz, &r.0, &r.1, &reference.0, ms)
    };
    runs.push(push(
        label::REFERENCE,
        Backend::Cpu,
        Precision::F64,
        scene.settings.lipschitz,
        &reference,
        ref_ms,
    )?);
    let (cpu32, ms) = timed_cpu(scene, Precision::F32);
    runs.push(push(
        label::CPU_F32,
        Backend::Cpu,
        Precision::F32,
        scene.settings.lipschitz,
        &cpu32,
        ms,
    )?);
    if let Some(r) = renderer {
        let (gpu32, ms) = timed_gpu(r, scene, Precision::F32)?;
        runs.push(push(
            label::GPU_F32,
            Backend::Gpu,
            Precision::F32,
            scene.settings.lipschitz,
            &gpu32,
            ms,
        )?);
        agreements.push(agreement(
            Precision::F32,
            scene.settings.lipschitz,
            &cpu32,
            &gpu32,
        )?);
        let (gpu64, ms) = timed_gpu(r, scene, Precision::F64)?;
        runs.push(push(
            label::GPU_F64,
            Backend::Gpu,
            Precision::F64,
            scene.settings.lipschitz,
            &gpu64,
            ms,
        )?);
        agreements.push(agreement(
            Precision::F64,
            scene.settings.lipschitz,
            &reference,
            &gpu64,
        )?);
    }
    if options.lipschitz_off && scene.settings.lipschitz && analysis.lipschitz() > 1.0 {
        let mut off = scene.clone();
        off.settings.lipschitz = false;
        let (cpu_off, ms) = timed_cpu(&off, Precision::F32);
        runs.push(push(
            label::CPU_F32_LOFF,
            Backend::Cpu,
            Precision::F32,
            false,
            &cpu_off,
            ms,
        )?);
        if let Some(r) = renderer {
            let (gpu_off, ms) = timed_gpu(r, &off, Precision::F32)?;
            runs.push(push(
                label::GPU_F32_LOFF,
                Backend::Gpu,
                Precision::F32,
                false,
                &gpu_off,
                ms,
            )?);
            agreements.push(agreement(Precision::F32, false, &cpu_off, &gpu_off)?);
        }
    }
    Ok(CaseReport {
        group: case.group.clone(),
        name: case.name.clone(),
        lipschitz: analysis.lipschitz(),
        coordinate_scale: numerics::coordinate_scale(scene, &analysis),
        epsilons_f32: numerics::effective_epsilons(scene, &analysis, Precision::F32),
        epsilons_f64: numerics::effective_epsilons(scene, &analysis, Precision::F64),
        warnings: numerics::warnings(scene, &analysis),
        runs,
        agreement: agreements,
    })
}

/// Runs every case; `progress(i, n, case)` is called before case i of n.
pub fn run_suite(
    cases: &[Case],
    options: &Options,
    renderer: Option<&VulkanRenderer>,
    progress: &mut dyn FnMut(usize, usize, &str),
) -> Result<StabilityReport> {
    let mut out = Vec::new();
    let mut trig = None;
    for (i, c) in cases.iter().enumerate() {
        progress(i, cases.len(), &c.id());
        out.push(run_case(c, options, renderer)?);
        if let (Some(r), true) = (renderer, c.name == TRIG_CASE) {
            trig = Some(trig_study(c, options, r)?);
        }
    }
    Ok(StabilityReport {
        device: renderer.map(|r| r.context().info().name.clone()),
        width: options.width,
        height: options.height,
        cases: out,
        trig,
    })
}

fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:.1e}")
    }
}

impl StabilityReport {
    /// The properties of the issue that fail, one line each (empty when all hold):
    /// no NaN/Inf pixel in any render; with Lipschitz handling on, no holes and no overshoots in
    /// a stiff case; no ray out of steps in a far case (`far_*`, where the distance-relative
    /// epsilon must keep the march converging); GPU and CPU agree in both precisions; the
    /// trig study's reduced kernels agree.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        for c in &self.cases {
            for r in &c.runs {
                if r.non_finite > 0 {
                    out.push(format!(
                        "{} {}: {} NaN/Inf colour channels",
                        c.id(),
                        r.label,
                        r.non_finite
                    ));
                }
                if !r.lipschitz {
                    continue;
                }
                if c.group == "stiff" && (r.holes > 0 || r.overshoot_rays > 0) {
                    out.push(format!(
                        "{} {}: {} holes, {} overshooting rays with Lipschitz handling on",
                        c.id(),
                        r.label,
                        r.holes,
                        r.overshoot_rays
                    ));
                }
                if c.name.starts_with("far_") && r.out_of_steps > 0 {
                    out.push(format!(
                        "{} {}: {} rays out of steps",
                        c.id(),
                        r.label,
                        r.out_of_steps
                    ));
                }
            }
            for a in &c.agreement {
                if !a.within_bounds {
                    out.push(format!(
                        "{}: GPU and CPU disagree in {}{} (max|Δ| {:.2e}, {} flips, {} off an edge)",
                        c.id(),
                        a.precision,
                        if a.lipschitz { "" } else { " with Lipschitz off" },
                        a.max_abs_interior,
                        a.flips,
                        a.flips_off_edge
                    ));
                }
            }
        }
        if let Some(t) = &self.trig {
            for r in t.rows.iter().filter(|r| r.reduced && !r.within_bounds) {
                out.push(format!(
                    "{}: reduced angles with {} sin/cos disagree with the CPU",
                    t.case, r.trig
                ));
            }
        }
        out
    }

    /// The report as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// The report as a text table: per case a header (Lipschitz bound, coordinate scale, hit
    /// epsilons per precision), a row per render and a line of GPU-against-CPU agreement.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "stability: {} cases at {}x{}, {}; reference = CPU f64",
            self.cases.len(),
            self.width,
            self.height,
            self.device
                .as_deref()
                .map(|d| format!("GPU = {d}"))
                .unwrap_or_else(|| "CPU only".into())
        );
        let _ = writeln!(
            o,
            "holes: reference hit inside its coverage, render missed; edge: missed on the reference's silhouette;\nghosts: hit where the reference missed; out: ran out of steps; over: rays with an overshooting step;\nfallback: degenerate normals; max|Δ|/depth: interior colour / relative depth difference from the reference;\nms: wall time of the render (GPU: with generating and compiling its kernel)."
        );
        for c in &self.cases {
            let e32 = &c.epsilons_f32;
            let e64 = &c.epsilons_f64;
            let _ = writeln!(
                o,
                "\n{}  L = {:.2}, coordinates up to {:.3e}; hit epsilon f32 max({:.2e}, {:.2e} t){}, f64 max({:.2e}, {:.2e} t)",
                c.id(),
                c.lipschitz,
                c.coordinate_scale,
                e32.floor,
                e32.rel,
                if e32.guarded { " [guarded]" } else { "" },
                e64.floor,
                e64.rel,
            );
            let _ = writeln!(
                o,
                "  {:<14} {:>7} {:>5} {:>5} {:>6} {:>5} {:>5} {:>8} {:>6} {:>12} {:>8} {:>8} {:>8}",
                "run",
                "NaN/Inf",
                "holes",
                "edge",
                "ghosts",
                "out",
                "over",
                "fallback",
                "hits",
                "steps mean/max",
                "max|Δ|",
                "depth",
                "ms"
            );
            for r in &c.runs {
                let _ = writeln!(
                    o,
                    "  {:<14} {:>7} {:>5} {:>5} {:>6} {:>5} {:>5} {:>8} {:>6} {:>12} {:>8} {:>8} {:>8.1}",
                    r.label,
                    r.non_finite,
                    r.holes,
                    r.edge_misses,
                    r.ghosts,
                    r.out_of_steps,
                    r.overshoot_rays,
                    r.normal_fallbacks,
                    r.hits,
                    format!("{:.1}/{}", r.mean_steps, r.max_steps),
                    sci(f64::from(r.max_abs_vs_ref)),
                    sci(r.max_rel_depth_vs_ref),
                    r.wall_ms
                );
            }
            if !c.agreement.is_empty() {
                let parts: Vec<String> = c
                    .agreement
                    .iter()
                    .map(|a| {
                        format!(
                            "{}{}: max|Δ| {}, {} flips ({} off edge), {}/{} identical, {}",
                            a.precision,
                            if a.lipschitz { "" } else { " L-off" },
                            sci(f64::from(a.max_abs_interior)),
                            a.flips,
                            a.flips_off_edge,
                            a.identical,
                            a.pixels,
                            if a.within_bounds { "agree" } else { "DISAGREE" }
                        )
                    })
                    .collect();
                let _ = writeln!(o, "  GPU vs CPU  {}", parts.join("; "));
            }
            for w in &c.warnings {
                let _ = writeln!(o, "  warning: {}", w.message);
            }
        }
        if let Some(t) = &self.trig {
            o.push('\n');
            o.push_str(&t.table());
        }
        o
    }
}
