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

/// The tolerance of a backend rendering `scene`: its step divisor and machine epsilon.
pub fn tolerance(scene: &Scene, backend: Backend) -> Tolerance {
    Tolerance {
        lipschitz: if scene.settings.lipschitz {
            scene.analyse().lipschitz()
        } else {
            1.0
        },
        machine_epsilon: backend.machine_epsilon(),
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
