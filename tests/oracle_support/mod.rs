//! What the oracle and relation tests share: rendering a scene on a backend, judging a frame
//! against the oracle, the scenes of the CI seed set.
#![allow(dead_code)]

pub mod relations;

use sdfmarch::Precision;
use sdfmarch::frame::Frame;
use sdfmarch::oracle::check::{self, OracleReport, Tolerance};
use sdfmarch::oracle::generate::Profile;
use sdfmarch::oracle::scenes::random_scene;
use sdfmarch::oracle::{Oracle, OracleImage};
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::scene::Scene;

/// The image size of the oracle checks: small, the oracle is slow on purpose.
pub const W: u32 = 48;
/// See [`W`].
pub const H: u32 = 36;

/// Rays out of steps allowed per frame where the oracle finds a surface (share of the pixels):
/// grazing rays along a surface and rays threading narrow gaps legitimately spend the budget.
pub const STEPS_SHARE: f64 = 0.01;

/// A backend a relation runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Backend {
    /// The CPU reference.
    Cpu(Precision),
    /// Lavapipe (the default Vulkan device).
    Vulkan(Precision),
}

impl Backend {
    /// The precision.
    pub fn precision(self) -> Precision {
        match self {
            Backend::Cpu(p) | Backend::Vulkan(p) => p,
        }
    }
    /// The machine epsilon of its precision.
    pub fn machine_epsilon(self) -> f64 {
        match self.precision() {
            Precision::F32 => f64::from(f32::EPSILON),
            Precision::F64 => f64::EPSILON,
        }
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Backend::Cpu(p) => write!(f, "cpu-{p}"),
            Backend::Vulkan(p) => write!(f, "vulkan-{p}"),
        }
    }
}

/// Renders a scene on a backend (`vk` needed for Vulkan) with the dispatch `settings`
/// (precision taken from the backend).
pub fn render(
    vk: Option<&VulkanRenderer>,
    backend: Backend,
    scene: &Scene,
    w: u32,
    h: u32,
    settings: &VulkanSettings,
) -> Result<Frame, String> {
    match backend {
        Backend::Cpu(p) => Ok(sdfmarch::cpu::render(scene, w, h, p, &|_| {})),
        Backend::Vulkan(p) => {
            let vk = vk.expect("a Vulkan renderer for a Vulkan backend");
            let s = VulkanSettings {
                precision: p,
                ..*settings
            };
            vk.render(scene, w, h, &s, &mut |_, _| {})
                .map(|r| r.frame)
                .map_err(|e| format!("{backend}: {e}"))
        }
    }
}

/// How much less precise than f32 rounding the Vulkan device's f32 builtins are, as its probe
/// measured them: set once per process by `tests/drivers.rs` for the driver a child runs on
/// ([`DriverBuiltins::from_probe`]); unset, the device rounds like the CPU (the system driver).
pub static DRIVER_BUILTINS: std::sync::OnceLock<DriverBuiltins> = std::sync::OnceLock::new();

/// A driver's f32 builtins in the oracle's terms (see [`tolerance`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverBuiltins {
    /// How many times the reference driver's ULP error the driver's worst arithmetic builtin
    /// errs (division, `1 / y`, sqrt, inversesqrt, normalize, which every kernel uses): ≥ 1.
    pub ulp_factor: f64,
    /// The driver's largest absolute sin/cos error on [−π, π] (the kernels reduce their angles
    /// there), a relative error of the coordinates a twist, bend or displacement rotates.
    pub trig_abs: f64,
}

impl DriverBuiltins {
    /// From the driver's probe and the reference (system) driver's.
    pub fn from_probe(
        driver: &sdfmarch::report::probe::ProbeReport,
        reference: &sdfmarch::report::probe::ProbeReport,
    ) -> DriverBuiltins {
        let ulp_factor = ["x / y", "1 / y", "sqrt", "inversesqrt", "normalize"]
            .iter()
            .filter_map(|b| Some(driver.max_ulps(b)? / reference.max_ulps(b)?))
            .fold(1.0, f64::max);
        let trig_abs = ["sin", "cos"]
            .iter()
            .filter_map(|b| driver.max_abs(b))
            .fold(0.0, f64::max);
        DriverBuiltins {
            ulp_factor,
            trig_abs,
        }
    }
}

/// Whether a scene's f32 kernel calls sin/cos (a twist, bend or displacement).
fn uses_trig(scene: &Scene) -> bool {
    use sdfmarch::codegen::{Variant, generate};
    let k = generate(
        scene,
        &scene.analyse(),
        Precision::F32,
        Variant::Specialised,
    );
    k.source.contains("#define rsin ")
}

/// The tolerance of a backend rendering `scene`: its step divisor and machine epsilon. On a
/// Vulkan device in f32 whose builtins [`DRIVER_BUILTINS`] describes, the machine epsilon is
/// f32's times its ULP factor, or its sin/cos error where the scene's kernel uses them and that
/// is larger: derived from the probe, the same for every scene with those builtins.
pub fn tolerance(scene: &Scene, backend: Backend) -> Tolerance {
    let mut machine_epsilon = backend.machine_epsilon();
    if let (Backend::Vulkan(Precision::F32), Some(d)) = (backend, DRIVER_BUILTINS.get()) {
        machine_epsilon *= d.ulp_factor;
        if d.trig_abs > machine_epsilon && uses_trig(scene) {
            machine_epsilon = d.trig_abs;
        }
    }
    Tolerance::of(scene, machine_epsilon)
}

/// What [`failures_of`] tells its caller: each relation's report, and which cases to skip.
pub struct Hooks<'a> {
    /// Hears of each relation's report.
    pub measure: &'a dyn Fn(&'static str, &sdfmarch::oracle::relate::RelationReport),
    /// True for a case not to run (a device without shaderFloat64 cannot render f64).
    pub skip: &'a dyn Fn(&relations::Case) -> bool,
}

/// Everything that fails for one scene on one backend: the oracle check (at most `steps_share`
/// of the pixels out of steps) and every relation of [`relations::cases`] (`seed` seeds their
/// choices) that `hooks` does not skip.
pub fn failures_of(
    vk: Option<&VulkanRenderer>,
    backend: Backend,
    name: &str,
    scene: &Scene,
    seed: u64,
    steps_share: f64,
    hooks: &Hooks,
) -> Vec<String> {
    let mut out = Vec::new();
    let oracle = Oracle::new(scene).expect("the scenes are valid");
    let image = oracle.render(W, H, false);
    match render(vk, backend, scene, W, H, &relations_settings()) {
        Err(e) => out.push(format!("{name} {backend}: {e}")),
        Ok(frame) => {
            let r = judge(&oracle, &image, &frame, backend);
            if !r.passes((r.pixels as f64 * steps_share) as usize) {
                out.push(format!("{name} {backend} against the oracle: {r}"));
            }
        }
    }
    for c in relations::cases(scene, backend, seed) {
        if (hooks.skip)(&c) {
            continue;
        }
        match relations::run(vk, &c, &oracle, &image) {
            Err(e) => out.push(format!("{name} {}: {e}", c.relation)),
            Ok(o) => {
                (hooks.measure)(c.relation, &o.report);
                if !o.report.passes() {
                    out.push(format!(
                        "{name} {backend} relation '{}' ({}): {}",
                        c.relation, c.label, o.report
                    ));
                }
            }
        }
    }
    out
}

/// The dispatch settings of the relations' renders (precision from the backend).
pub fn relations_settings() -> VulkanSettings {
    VulkanSettings {
        tile: [32, 32],
        ..Default::default()
    }
}

/// A frame judged against the oracle's image of the same scene.
pub fn judge(
    oracle: &Oracle,
    image: &OracleImage,
    frame: &Frame,
    backend: Backend,
) -> OracleReport {
    judge_as(oracle, image, frame, oracle.scene(), backend)
}

/// A frame of `scene` (whose surfaces are the oracle's scene's) judged against the oracle:
/// materials and step divisor from `scene`.
pub fn judge_as(
    oracle: &Oracle,
    image: &OracleImage,
    frame: &Frame,
    scene: &Scene,
    backend: Backend,
) -> OracleReport {
    let materials = scene.analyse().materials.materials;
    check::against(oracle, image, frame, &materials, &tolerance(scene, backend))
}

/// True when a report passes with the out-of-steps allowance of [`STEPS_SHARE`].
pub fn passes(r: &OracleReport) -> bool {
    r.passes((r.pixels as f64 * STEPS_SHARE) as usize)
}

/// The random scene of a seed (the default profile), with a step budget that fits its
/// Lipschitz bound: 1024 steps, 4096 from L = 8 on (steps scale with L; a smooth blend of a
/// steep twist reaches L = 40).
pub fn scene(seed: u64) -> Scene {
    let mut s = random_scene(seed, &Profile::default()).0;
    if s.analyse().lipschitz() >= 8.0 {
        s.settings.max_steps = 4096;
    }
    s
}
