//! The sweep: the marcher configurations a study renders, axis by axis or as a grid.

use serde::{Deserialize, Serialize};

use crate::precision::Precision;
use crate::render::{Variant, VulkanSettings};
use crate::scene::{AoSettings, NormalMethod, Scene};

use super::*;

/// One set of marcher settings to measure.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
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
    #[serde(
        serialize_with = "serialize_normals",
        deserialize_with = "deserialize_normals"
    )]
    pub normals: NormalMethod,
    /// Ambient-occlusion samples (0 = AO off; spacing and strength stay the scene's).
    pub ao_samples: u32,
    /// Precision of the kernel.
    pub precision: Precision,
    /// Kernel variant.
    #[serde(rename = "kernel")]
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
            parts.push(self.variant.name().into());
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

pub(super) fn push_new(out: &mut Vec<Config>, items: Vec<Config>) {
    for c in items {
        if !out.contains(&c) {
            out.push(c);
        }
    }
}
