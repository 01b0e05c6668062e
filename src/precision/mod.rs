//! The floating-point precision of a render, below every layer (the scene checks values against
//! it, the plan, both backends and the reports take it), and the numbers the marcher computes in
//! it: the scalar [`real::Real`] (f32 or f64) and its vector [`vec3::V3`], in which a primitive's
//! parameters are held from the scene layer up (`crate::real`, `crate::vec3` at the crate root).

pub mod real;
pub mod vec3;

use serde::{Deserialize, Serialize};

/// Floating-point precision of a render.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Precision {
    /// 32-bit floats (`f32` in reports, as on the command line; `F32` is read too).
    #[default]
    #[serde(alias = "F32")]
    F32,
    /// 64-bit floats (`f64`).
    #[serde(alias = "F64")]
    F64,
}

impl Precision {
    /// The value `v` as this precision holds it (rounded to nearest, widened back to f64).
    pub fn round(self, v: f64) -> f64 {
        match self {
            Precision::F32 => f64::from(v as f32),
            Precision::F64 => v,
        }
    }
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
