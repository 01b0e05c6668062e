//! Sine and cosine of warp and noise angles, range-reduced to [−π, π] first, with the constants
//! of [`crate::plan::trig`] (which explains the reduction).

use crate::plan::trig::{INV_TWO_PI, TWO_PI_HI, TWO_PI_LO};
use crate::precision::real::Real;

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

    /// What lets a kernel leave the reduction out where the plan bounds its angles
    /// ([`crate::plan::trig::UNREDUCED_MAX`]): on [−3, 3] it is the identity, bit for bit, in
    /// both precisions (±0 included).
    #[test]
    fn the_reduction_is_the_identity_up_to_the_unreduced_bound() {
        let max = crate::plan::trig::UNREDUCED_MAX;
        for i in -30_000i32..=30_000 {
            let x = f64::from(i) * max / 30_000.0;
            assert_eq!(reduce_angle(x).to_bits(), x.to_bits(), "{x}");
            let xf = x as f32;
            assert_eq!(reduce_angle(xf).to_bits(), xf.to_bits(), "{xf}");
        }
        for x in [0.0f32, -0.0, 3.0, -3.0, f32::MIN_POSITIVE, -1e-30] {
            assert_eq!(reduce_angle(x).to_bits(), x.to_bits(), "{x}");
            assert_eq!(reduce_angle(f64::from(x)).to_bits(), f64::from(x).to_bits());
        }
    }
}
