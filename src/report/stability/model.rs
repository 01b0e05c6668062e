//! The stability suite's data: its cases (the built-in suite or a folder), options, agreement
//! bounds and the per-run, per-case and trig-study results.

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::frame::diff::{self, DiffStats};
use crate::precision::Precision;
use crate::render::{Backend, RenderError};
use crate::scene::numerics::{Epsilons, Warning};
use crate::scene::{Scene, SceneError};

/// Errors of the stability report.
#[derive(Debug, thiserror::Error)]
pub enum StabilityError {
    /// A case's scene could not be loaded.
    #[error(transparent)]
    Scene(#[from] SceneError),
    /// A kernel could not be generated or compiled, or the Vulkan device failed.
    #[error("{case}: {source}")]
    Render {
        /// The case.
        case: String,
        /// The cause.
        #[source]
        source: Box<RenderError>,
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
    (
        "stiff",
        "bend",
        include_str!("../../../scenes/stiff/bend.ron"),
    ),
    (
        "stiff",
        "edges_corners",
        include_str!("../../../scenes/stiff/edges_corners.ron"),
    ),
    (
        "stiff",
        "noise",
        include_str!("../../../scenes/stiff/noise.ron"),
    ),
    (
        "stiff",
        "onion_thin",
        include_str!("../../../scenes/stiff/onion_thin.ron"),
    ),
    (
        "stiff",
        "smooth_k_large",
        include_str!("../../../scenes/stiff/smooth_k_large.ron"),
    ),
    (
        "stiff",
        "smooth_k_small",
        include_str!("../../../scenes/stiff/smooth_k_small.ron"),
    ),
    (
        "stiff",
        "twist_l2",
        include_str!("../../../scenes/stiff/twist_l2.ron"),
    ),
    (
        "stiff",
        "twist_l20",
        include_str!("../../../scenes/stiff/twist_l20.ron"),
    ),
    (
        "stiff",
        "twist_l5",
        include_str!("../../../scenes/stiff/twist_l5.ron"),
    ),
    (
        "extreme",
        "far_1e3",
        include_str!("../../../scenes/extreme/far_1e3.ron"),
    ),
    (
        "extreme",
        "far_1e4",
        include_str!("../../../scenes/extreme/far_1e4.ron"),
    ),
    (
        "extreme",
        "far_1e5",
        include_str!("../../../scenes/extreme/far_1e5.ron"),
    ),
    (
        "extreme",
        "grazing_plane",
        include_str!("../../../scenes/extreme/grazing_plane.ron"),
    ),
    (
        "extreme",
        "huge_1e5_surface",
        include_str!("../../../scenes/extreme/huge_1e5_surface.ron"),
    ),
    (
        "extreme",
        "huge_1e5_whole",
        include_str!("../../../scenes/extreme/huge_1e5_whole.ron"),
    ),
    (
        "extreme",
        "inside_solid",
        include_str!("../../../scenes/extreme/inside_solid.ron"),
    ),
    (
        "extreme",
        "subpixel",
        include_str!("../../../scenes/extreme/subpixel.ron"),
    ),
    (
        "extreme",
        "tiny_1e-4",
        include_str!("../../../scenes/extreme/tiny_1e-4.ron"),
    ),
    (
        "extreme",
        "twist_tall_column",
        include_str!("../../../scenes/extreme/twist_tall_column.ron"),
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
    /// Also judge every render against the independent oracle ([`crate::oracle`]): holes,
    /// ghosts and silhouettes the shared plan cannot see ([`OracleCounts`]).
    pub oracle: bool,
}

impl Default for Options {
    /// 97×61 (the size the suite's epsilons are chosen for), Lipschitz-off runs on, 8×8, the
    /// oracle on.
    fn default() -> Self {
        Options {
            width: 97,
            height: 61,
            lipschitz_off: true,
            workgroup: [8, 8],
            oracle: true,
        }
    }
}

/// A render judged against the independent oracle ([`crate::oracle::check`]), which finds the
/// scene model's surfaces from the sign of its own field: what the renderer may do is its
/// stop band (its epsilon, step divisor and precision), anything beyond is counted here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct OracleCounts {
    /// Ghosts: hits where no surface lies within the renderer's stop radius (the oracle's
    /// phantoms): a surface drawn where the scene has none.
    pub ghosts: usize,
    /// Hits behind the oracle's first surface (the march stepped into or through a solid).
    pub overshoots: usize,
    /// Misses where the oracle hits inside its coverage (all eight neighbours hit).
    pub holes: usize,
    /// Misses on the oracle's silhouette.
    pub silhouette: usize,
    /// Hits with a material found nowhere near the hit point.
    pub material: usize,
    /// Hits short of the oracle's surface within the renderer's tolerance (accepted).
    pub near_misses: usize,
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
    /// Most steps a ray of this render took (the setting is `max_steps` elsewhere).
    #[serde(rename = "max_steps_taken")]
    pub max_steps: u32,
    /// Largest linear RGB difference from the reference where both hit the same material or
    /// both missed.
    pub max_abs_vs_ref: f32,
    /// RMSE of linear RGB against the reference over all pixels.
    pub rmse_vs_ref: f64,
    /// Largest relative depth difference from the reference where both hit the same material.
    pub max_rel_depth_vs_ref: f64,
    /// Wall time of the render in milliseconds (seconds in JSON, `wall_s`).
    #[serde(
        rename = "wall_s",
        serialize_with = "crate::report::common::schema::ms_as_s"
    )]
    pub wall_ms: f64,
    /// The render judged against the oracle ([`Options::oracle`]).
    pub oracle: Option<OracleCounts>,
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

/// The interior bound of f32 comparisons with Lipschitz handling off. Such a march overshoots
/// into the surface, so its hit points and normals lie inside the solid where the driver's
/// last-bit sin/cos differences in a steep twist are amplified: measured 6.2e-4 at 2 of 5917
/// pixels on stiff/twist_l20 (rate 47) once the twist's far field takes the distance to its box
/// (which changes where the overshooting rays land), 1.7e-5 elsewhere.
pub const LIPSCHITZ_OFF_INTERIOR_F32: f32 = 1e-3;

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
    /// The magnitude of the coordinates the march computes with ([`crate::scene::numerics::coordinate_scale`]).
    pub coordinate_scale: f64,
    /// The hit epsilons in f32 ([`crate::scene::numerics::effective_epsilons`]).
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
    #[serde(serialize_with = "crate::report::common::schema::opt_device_info")]
    pub device: Option<crate::render::DeviceInfo>,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Per case.
    pub cases: Vec<CaseReport>,
    /// The trig study, when a device ran and the suite has the tall twisted column.
    pub trig: Option<TrigStudy>,
}

/// The name of the case the [`super::trig_study`] uses.
pub const TRIG_CASE: &str = "twist_tall_column";

/// One kernel of the [`super::trig_study`] against the CPU f32 reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrigRow {
    /// `driver` (the device's sin/cos) or `spec-minimum` (the model of the least accurate
    /// conformant device, [`crate::render::diagnostics::TrigOptions::spec_minimum`]).
    pub trig: String,
    /// Angles range-reduced before sin/cos (the shipped kernels) or not
    /// ([`crate::render::diagnostics::TrigOptions::reduced`]).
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

/// The interior bound of the spec-minimum rows of the [`super::trig_study`] (measured on lavapipe
/// with reduced angles: 8.9e-3).
pub const SPEC_MIN_INTERIOR: f32 = 0.05;

/// GPU f32 renders of a twisted column whose angles reach far beyond [−π, π], with the driver's
/// sin/cos and with the spec-minimum model, each with and without the range reduction, against
/// the CPU f32 render.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrigStudy {
    /// The case.
    pub case: String,
    /// The largest angle the warps pass to sin/cos before reduction
    /// ([`crate::scene::numerics::max_trig_angle`]).
    pub max_angle: f64,
    /// One row per kernel.
    pub rows: Vec<TrigRow>,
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
