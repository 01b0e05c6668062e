//! Camera, lights, background and marcher settings.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A pinhole camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    /// Eye position.
    pub eye: DVec3,
    /// Point looked at.
    pub target: DVec3,
    /// Up direction (need not be orthogonal to the view direction, must not be parallel to it).
    #[serde(default = "Camera::default_up")]
    pub up: DVec3,
    /// Vertical field of view in degrees (0 < fov < 180).
    #[serde(default = "Camera::default_fov")]
    pub fov: f64,
}

impl Camera {
    fn default_up() -> DVec3 {
        DVec3::Y
    }
    fn default_fov() -> f64 {
        45.0
    }
}

impl Default for Camera {
    fn default() -> Self {
        Camera {
            eye: DVec3::new(0.0, 1.5, -6.0),
            target: DVec3::new(0.0, 0.5, 0.0),
            up: DVec3::Y,
            fov: 45.0,
        }
    }
}

/// A light source. Lights have no fall-off, as the seed's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Light {
    /// A point light.
    Point {
        /// Position.
        position: DVec3,
        /// Linear RGB colour.
        #[serde(default = "one3")]
        color: DVec3,
        /// Intensity multiplier.
        #[serde(default = "one")]
        intensity: f64,
    },
    /// A directional light; `direction` points from the light towards the scene.
    Directional {
        /// Direction of travel of the light (non-zero).
        direction: DVec3,
        /// Linear RGB colour.
        #[serde(default = "one3")]
        color: DVec3,
        /// Intensity multiplier.
        #[serde(default = "one")]
        intensity: f64,
    },
}

fn one() -> f64 {
    1.0
}
fn one3() -> DVec3 {
    DVec3::ONE
}

impl Default for Light {
    fn default() -> Self {
        Light::Point {
            position: DVec3::new(-4.0, 6.0, -5.0),
            color: DVec3::ONE,
            intensity: 1.0,
        }
    }
}

/// What rays that hit nothing return.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Background {
    /// A constant colour.
    Color(DVec3),
    /// A vertical gradient: `mix(bottom, top, 0.5 + 0.5 · dir.y)`.
    Gradient {
        /// Colour straight up.
        top: DVec3,
        /// Colour straight down.
        bottom: DVec3,
    },
}

impl Default for Background {
    fn default() -> Self {
        Background::Color(DVec3::ZERO)
    }
}

/// How surface normals are estimated from the distance field.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub enum NormalMethod {
    /// Central differences: six distance evaluations.
    #[default]
    Central,
    /// The tetrahedron technique: four evaluations.
    Tetrahedron,
}

/// The seed's ambient occlusion: `samples` distances sampled along the normal `spacing` apart.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AoSettings {
    /// Number of samples (≥ 1).
    pub samples: u32,
    /// Distance between samples along the normal (> 0).
    pub spacing: f64,
    /// Strength of the darkening (≥ 0).
    pub strength: f64,
}

impl Default for AoSettings {
    fn default() -> Self {
        AoSettings {
            samples: 5,
            spacing: 0.1,
            strength: 3.0,
        }
    }
}

/// Soft shadows by marching towards each light (penumbra estimate `hardness · d / t`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShadowSettings {
    /// Penumbra hardness (> 0; larger = sharper).
    #[serde(default = "ShadowSettings::default_hardness")]
    pub hardness: f64,
    /// Maximum steps of a shadow ray (≥ 1).
    #[serde(default = "ShadowSettings::default_steps")]
    pub max_steps: u32,
}

impl ShadowSettings {
    fn default_hardness() -> f64 {
        8.0
    }
    fn default_steps() -> u32 {
        64
    }
}

impl Default for ShadowSettings {
    fn default() -> Self {
        ShadowSettings {
            hardness: Self::default_hardness(),
            max_steps: Self::default_steps(),
        }
    }
}

/// Marcher and shading settings. Every field has a default, so a scene file may omit any.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Settings {
    /// Maximum sphere-tracing steps per ray (≥ 1).
    pub max_steps: u32,
    /// Hit epsilon relative to the distance travelled: a hit when `d < max(floor, rel · t)`.
    pub hit_epsilon: f64,
    /// Smallest hit epsilon.
    pub hit_epsilon_floor: f64,
    /// Far plane: rays that pass it miss.
    pub far: f64,
    /// Offset of the finite differences of the normal estimate (at least the hit epsilon is used).
    pub normal_epsilon: f64,
    /// How normals are estimated.
    pub normals: NormalMethod,
    /// Ambient occlusion, or none.
    pub ao: Option<AoSettings>,
    /// Soft shadows, or none.
    pub shadows: Option<ShadowSettings>,
    /// Divide each step by the scene's Lipschitz bound (safe marching of warped fields).
    pub lipschitz: bool,
    /// Over-relaxation factor ω of the step (1 = plain sphere tracing; 1 < ω < 2 with fallback).
    pub relaxation: f64,
    /// Skip union children and primary rays by their bounds (`src/plan/cull.rs`); the image does
    /// not change (rays proven to miss are reported as `Far` after 0 steps).
    pub culling: bool,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            max_steps: 256,
            hit_epsilon: 5e-4,
            hit_epsilon_floor: 1e-4,
            far: 100.0,
            normal_epsilon: 1e-3,
            normals: NormalMethod::Central,
            ao: Some(AoSettings::default()),
            shadows: None,
            lipschitz: true,
            relaxation: 1.0,
            culling: true,
        }
    }
}
