//! The scene model: a tree of SDF nodes plus camera, lights, background, exposure and marcher
//! settings. Scenes are read from RON files ([`Scene::from_ron_file`]) or built with
//! [`builder`]; [`Scene::validate`] checks every value and names the node path of a bad one;
//! [`analysis`] derives bounds, Lipschitz bounds and the set of features a scene uses.

pub mod analysis;
pub mod builder;
mod checks;
mod error;
mod node;
#[doc(hidden)]
pub mod numerics;
mod parse;
mod precision;
pub(crate) mod primitive;
mod radii;
mod settings;
mod validate;

pub use analysis::{Aabb, Analysis, Feature, MaterialTable, NodeInfo};
pub use error::{Result, SceneError};
pub(crate) use node::any_primitive;
pub use node::{Axis, Checker, CheckerAxes, Material, Node};
pub use parse::{MAX_SCENE_BYTES, RON_RECURSION_LIMIT};
pub use primitive::{Arg, Prim, PrimKind};
pub use settings::{AoSettings, Background, Camera, Light, NormalMethod, Settings, ShadowSettings};
pub use validate::MAX_DEPTH;

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A complete scene: what to draw and how to light, frame and march it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// The camera.
    pub camera: Camera,
    /// The lights (at least one).
    pub lights: Vec<Light>,
    /// What rays that hit nothing see.
    #[serde(default)]
    pub background: Background,
    /// Ambient light colour added to every lit surface (scaled by ambient occlusion).
    #[serde(default = "Scene::default_ambient")]
    pub ambient: DVec3,
    /// Exposure of the tone map `1 - exp(-exposure · c)` (the seed's `exposure`).
    #[serde(default = "Scene::default_exposure")]
    pub exposure: f64,
    /// Marcher and shading settings.
    #[serde(default)]
    pub settings: Settings,
    /// The scene tree.
    pub root: Node,
}

impl Scene {
    fn default_ambient() -> DVec3 {
        DVec3::splat(0.15)
    }
    fn default_exposure() -> f64 {
        1.5
    }

    /// Source text of the built-in seed scene (`scenes/seed.ron`).
    pub const SEED_RON: &'static str = include_str!("../../scenes/seed.ron");

    /// The built-in default scene: Sebastian Sylvan's "Ray tracing signed distance functions" —
    /// a twisted column, spheres, a checker floor, one light and soft ambient occlusion.
    pub fn seed() -> Scene {
        Scene::from_ron_str(Self::SEED_RON, "scenes/seed.ron")
            .expect("the built-in seed scene is valid (checked by tests)")
    }

    /// A scene with default camera, light and settings around a root node.
    pub fn new(root: Node) -> Scene {
        Scene {
            camera: Camera::default(),
            lights: vec![Light::default()],
            background: Background::default(),
            ambient: Self::default_ambient(),
            exposure: Self::default_exposure(),
            settings: Settings::default(),
            root,
        }
    }

    /// Analyses the scene: material table, per-node bounds and Lipschitz bounds, features.
    /// The scene should be valid ([`Scene::validate`]); loading functions validate already.
    pub fn analyse(&self) -> Analysis {
        Analysis::of(self)
    }

    /// A stable 64-bit hash of the scene (FNV-1a over its canonical RON text), used as a cache key.
    /// The text is written with the reader's recursion limit ([`parse::RON_RECURSION_LIMIT`]), so
    /// every scene that can be read has its own text (a scene too deep to be written hashes its
    /// debug form instead).
    pub fn content_hash(&self) -> u64 {
        let text = parse::to_ron_with(self, None).unwrap_or_else(|_| format!("{self:?}"));
        crate::fnv::fnv1a(text.as_bytes())
    }

    /// A SHA-256 of the scene's exact binary form ([`crate::files::sealed::key_of`]: every
    /// float's bits, every list's length, every variant's index): the key of the kernel caches,
    /// which two different scenes cannot share. No text is written, so it costs a fraction of
    /// [`Scene::content_hash`] (16384 spheres: ~0.55 ms, ~0.9 ms as a process's first, against
    /// ~8 ms). A tree deeper than a scene that can be read ([`MAX_DEPTH`]) is keyed by its
    /// canonical text as `content_hash` hashes it.
    pub fn content_key(&self) -> crate::files::sealed::Key {
        const LABEL: &[u8] = b"sdfmarch scene";
        if !self.root.deeper_than(MAX_DEPTH + 1)
            && let Some(k) = crate::files::sealed::key_of(LABEL, self)
        {
            return k;
        }
        let text = parse::to_ron_with(self, None).unwrap_or_else(|_| format!("{self:?}"));
        crate::files::sealed::key(&[b"sdfmarch scene (text)", text.as_bytes()])
    }

    /// The scene as pretty RON text, readable by [`Scene::from_ron_str`] (empty when the tree
    /// is too deep to be written: deeper than any scene that can be read).
    pub fn to_ron(&self) -> String {
        let cfg = ron::ser::PrettyConfig::new()
            .struct_names(true)
            .depth_limit(64);
        parse::to_ron_with(self, Some(cfg)).unwrap_or_default()
    }
}
