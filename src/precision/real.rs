//! The marcher's scalar type: one generic source for f32 and f64 (the lowered tree holds it, the
//! CPU reference computes in it).

use num_traits::{Float, FloatConst};

use super::Precision;

/// A float the reference marcher can run in (f32 or f64).
pub trait Real: Float + FloatConst + Send + Sync + std::fmt::Debug + 'static {
    /// The precision this type is.
    const PRECISION: Precision;
    /// Converts a scene parameter (always f64 in the scene model) to this precision, rounding to
    /// nearest as the GPU's literal parsing does.
    fn of(v: f64) -> Self;
    /// Widens to f64.
    fn f64(self) -> f64;
    /// Narrows to f32 for the output frame.
    fn f32(self) -> f32 {
        self.f64() as f32
    }
}

impl Real for f32 {
    const PRECISION: Precision = Precision::F32;
    fn of(v: f64) -> Self {
        v as f32
    }
    fn f64(self) -> f64 {
        f64::from(self)
    }
    fn f32(self) -> f32 {
        self
    }
}

impl Real for f64 {
    const PRECISION: Precision = Precision::F64;
    fn of(v: f64) -> Self {
        v
    }
    fn f64(self) -> f64 {
        self
    }
}

/// Clamps `x` to `[lo, hi]` as GLSL's `clamp` (min(max(x, lo), hi)).
pub fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    x.max(lo).min(hi)
}
