//! # sdfmarch
//!
//! A headless Vulkan compute renderer for signed-distance-function scenes, with a CPU reference
//! implementation of the same maths that every GPU result is diffed against.
//!
//! A [`scene::Scene`] is a tree of SDF primitives, boolean and smooth operators, domain warps and
//! materials, read from a RON file or built with [`scene::builder`]. The CPU backend
//! ([`cpu::render`]) sphere-traces it in f32 or f64 and returns a [`frame::Frame`] of linear
//! RGBA plus per-pixel AOVs.
//!
//! ```
//! use sdfmarch::scene::builder::*;
//! use sdfmarch::scene::{Axis, CheckerAxes, Material, Scene};
//! use sdfmarch::{Precision, cpu};
//!
//! let floor = plane([0.0, 1.0, 0.0], 0.0)
//!     .material(Material::new([0.9, 0.9, 0.9], 8.0, 0.1).with_checker([0.1; 3], 1.0, CheckerAxes::XZ));
//! let column = rounded_box([0.4, 1.5, 0.4], 0.05)
//!     .twist(Axis::Y, 1.0)
//!     .translate([0.0, 1.5, 0.0])
//!     .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5));
//! let scene = Scene::new(union([column, floor])).with_camera([0.0, 2.0, -6.0], [0.0, 1.0, 0.0], 40.0);
//! scene.validate().unwrap();
//!
//! let frame = cpu::render(&scene, 64, 48, Precision::F32, &|_| {});
//! assert_eq!(frame.len(), 64 * 48);
//! assert_eq!(frame.non_finite_count(), 0);
//! sdfmarch::frame::output::write_image(&frame, scene.exposure as f32, &std::env::temp_dir().join("doc.png")).unwrap();
//! ```
//!
//! The modules are layers, each importing only from those below it (docs/architecture.md,
//! checked by `tests/architecture.rs`): [`files`] (atomic writes, sealed caches, bounded reads)
//! and [`fnv`]; [`scene`] and [`frame`]; [`plan`] and [`abi`]; [`cpu`]
//! and [`codegen`]; [`gpu`]; [`render`] (the entry point over both backends); [`report`]. The
//! most used types are re-exported here.

pub mod abi;
pub mod codegen;
pub mod cpu;
pub mod files;
pub mod fnv;
pub mod frame;
pub mod gpu;
pub mod oracle;
pub mod plan;
pub mod render;
pub mod report;
pub mod scene;
#[cfg(feature = "testing")]
pub mod testing;

pub use frame::Frame;
pub use render::{Backend, Variant, VulkanRenderer, VulkanSettings};
pub use scene::Scene;

use serde::{Deserialize, Serialize};

/// Floating-point precision of a render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
pub enum Precision {
    /// 32-bit floats.
    #[default]
    F32,
    /// 64-bit floats.
    F64,
}

impl std::fmt::Display for Precision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Precision::F32 => "f32",
            Precision::F64 => "f64",
        })
    }
}

impl std::str::FromStr for Precision {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "f32" => Ok(Precision::F32),
            "f64" => Ok(Precision::F64),
            o => Err(format!("unknown precision '{o}' (expected f32 or f64)")),
        }
    }
}
