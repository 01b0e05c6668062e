//! Sine and cosine of warp and noise angles, range-reduced to [−π, π] first.
//!
//! GPU sin/cos are only specified on [−π, π] (Vulkan's precision table: absolute error 2⁻¹¹
//! there, nothing said outside), but a twist angle `rate · y` on a tall column, a bend angle on a
//! long plank or a noise phase `frequency · x` far from the origin leaves that range quickly. So
//! every backend reduces the angle itself, with the same operations in the same order (the GLSL
//! is `shaders/trig_reduce.glsl`), and the driver's sin/cos only ever see [−π, π]:
//!
//! `k = floor(x / 2π + 1/2)`, `r = (x − k · HI) − k · LO`, with `HI + LO = 2π` and `HI` = 6.28125
//! (8 significant bits, so `k · HI` is exact for |k| < 2¹⁶ in f32 and far beyond in f64, and
//! `x − k · HI` is exact near the multiple). The reduced angle is then within a few ulp of the
//! exact `x mod 2π` — an error no larger than the rounding of `x` itself.

use super::real::Real;

/// The high part of 2π (exactly representable in 8 bits).
pub const TWO_PI_HI: f64 = 6.28125;
/// The low part of 2π: `2π − TWO_PI_HI` (rounded to the marcher's precision on use).
pub const TWO_PI_LO: f64 = std::f64::consts::TAU - TWO_PI_HI;
/// 1 / 2π (rounded to the marcher's precision on use).
pub const INV_TWO_PI: f64 = 1.0 / std::f64::consts::TAU;

/// `x` reduced to about [−π, π]: `x − 2πk` for the nearest whole k (see the module documentation;
/// k is rounded from `x / 2π`, so |r| can pass π by a few ulps of x).
pub fn reduce_angle<T: Real>(x: T) -> T {
    let k = (x * T::of(INV_TWO_PI) + T::of(0.5)).floor();
    (x - k * T::of(TWO_PI_HI)) - k * T::of(TWO_PI_LO)
}

/// Sine and cosine of an angle, reduced first: `(sin x, cos x)`.
pub fn sin_cos<T: Real>(x: T) -> (T, T) {
    let r = reduce_angle(x);
    (r.sin(), r.cos())
}

/// Sine of an angle, reduced first.
pub fn sin<T: Real>(x: T) -> T {
    reduce_angle(x).sin()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_angles_lie_in_minus_pi_to_pi_and_keep_sin_and_cos() {
        let pi = std::f64::consts::PI;
        for i in -20_000i32..20_000 {
            let x = f64::from(i) * 0.731 + 0.01;
            let r = reduce_angle(x);
            // k is rounded from x / 2π, so |r| may pass π by a few ulps of x.
            assert!(r.abs() <= pi + 8.0 * x.abs() * f64::EPSILON, "{x} -> {r}");
            assert!((r.sin() - x.sin()).abs() < 1e-12 && (r.cos() - x.cos()).abs() < 1e-12);
            let xf = x as f32;
            let rf = reduce_angle(xf);
            let slack = 8.0 * xf.abs() * f32::EPSILON;
            assert!(rf.abs() <= std::f32::consts::PI + slack, "{xf} -> {rf}");
            // The f32 angle itself carries half an ulp of error; the reduction adds about that.
            let tol = 2.0 * f64::from(xf.abs()) * f64::from(f32::EPSILON) + 1e-6;
            let exact = f64::from(xf);
            assert!(
                (f64::from(rf.sin()) - exact.sin()).abs() < tol,
                "sin({xf}): {} vs {}",
                rf.sin(),
                exact.sin()
            );
        }
    }

    #[test]
    fn small_angles_are_left_alone() {
        for x in [0.0f32, 1e-30, -1e-7, 0.5, -3.0, 3.1] {
            assert_eq!(reduce_angle(x), x, "{x}");
        }
    }
}
