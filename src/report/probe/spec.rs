//! The Vulkan specification's precision requirements for single-precision instructions
//! ("Precision and Operation of SPIR-V Instructions", the tables *Precision of core SPIR-V
//! Instructions* and *Precision of GLSL.std.450 Instructions*), as error bounds the probe checks
//! each measured result against, and the spec's `ulp(x)`.
//!
//! | builtin | requirement |
//! |---|---|
//! | `x / y` (`OpFDiv`) | 2.5 ULP for \|y\| in [2⁻¹²⁶, 2¹²⁶] |
//! | `exp(x)`, `exp2(x)` | 3 + 2·\|x\| ULP |
//! | `log`, `log2` | 3 ULP outside [0.5, 2]; absolute error < 2⁻²¹ inside |
//! | `pow(x, y)` | inherited from `exp2(y × log2(x))` |
//! | `sqrt` | inherited from `1.0 / inversesqrt()` |
//! | `inversesqrt` | 2 ULP |
//! | `sin`, `cos` | absolute error ≤ 2⁻¹¹ inside [−π, π]; nothing outside |
//! | `normalize(x)` | inherited from `x × inversesqrt(dot(x, x))` |
//! | `OpFAdd`, `OpFSub`, `OpFMul` | correctly rounded; `NoContraction` (GLSL `precise`) forbids fusing them |
//!
//! An *inherited* bound is the spec's rule: every value the formula can give when each of its
//! operations errs within its own bound is permitted, so the allowed error is the largest distance
//! from the exact result to the ends of that range. The bounds here follow each formula's
//! operations with interval arithmetic in f64.

use serde::{Deserialize, Serialize};

/// ε of f32: the relative size of one ULP at 1.
const EPS: f64 = f32::EPSILON as f64;

/// The specification's `ulp(x)` for single precision: the smallest distance between two
/// distinct finite f32 values `a ≤ x ≤ b` (so `2^(e−23)` inside a binade `[2^e, 2^(e+1))`,
/// `2^(e−24)` at a power of two itself, `2^-149` among subnormals).
pub fn ulp32(x: f64) -> f64 {
    let a = x.abs();
    if !a.is_finite() {
        return f64::from(f32::MAX) * EPS / 2.0;
    }
    if a < f64::from(f32::MIN_POSITIVE) {
        return 2f64.powi(-149);
    }
    let e = a.log2().floor();
    // log2 may round across a binade boundary; settle e exactly.
    let mut e = e as i32;
    if 2f64.powi(e) > a {
        e -= 1;
    } else if 2f64.powi(e + 1) <= a {
        e += 1;
    }
    if a == 2f64.powi(e) && e > -126 {
        2f64.powi(e - 24)
    } else {
        2f64.powi(e - 23)
    }
}

/// An error measured in the spec's ULPs of the exact value.
pub fn ulps_of(err: f64, exact: f64) -> f64 {
    err / ulp32(exact)
}

/// What the specification requires of one builtin at one input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Bound {
    /// At most this many ULPs of the exact result.
    Ulps(f64),
    /// At most this absolute error.
    Abs(f64),
    /// At most this absolute error, computed from the formula the result inherits its
    /// precision from.
    Inherited(f64),
    /// Correctly rounded: one of the two f32 values around the exact result.
    CorrectlyRounded,
    /// The specification promises nothing here (sin/cos outside [−π, π], a division by a
    /// divisor outside [2⁻¹²⁶, 2¹²⁶]).
    None,
}

impl Bound {
    /// The largest error the bound allows at a result `exact`; `None` for [`Bound::None`].
    pub fn allowed(self, exact: f64) -> Option<f64> {
        match self {
            Bound::Ulps(n) => Some(n * ulp32(exact)),
            Bound::Abs(e) | Bound::Inherited(e) => Some(e),
            Bound::CorrectlyRounded => Some(ulp32(exact)),
            Bound::None => None,
        }
    }
}

/// The interval of values a correctly rounded operation may return for an exact value in
/// `[lo, hi]` (one ULP either way).
fn rounded(lo: f64, hi: f64) -> (f64, f64) {
    (lo - ulp32(lo), hi + ulp32(hi))
}

/// The largest distance from `exact` to an end of `[lo, hi]`.
fn spread(exact: f64, (lo, hi): (f64, f64)) -> f64 {
    (exact - lo).abs().max((hi - exact).abs())
}

/// `sin`, `cos`: 2⁻¹¹ absolute inside [−π, π].
pub fn sin_cos(x: f64) -> Bound {
    if x.abs() <= std::f64::consts::PI {
        Bound::Abs(2f64.powi(-11))
    } else {
        Bound::None
    }
}

/// `exp(x)`, `exp2(x)`: 3 + 2·|x| ULP.
pub fn exp(x: f64) -> Bound {
    Bound::Ulps(3.0 + 2.0 * x.abs())
}

/// `log(x)`, `log2(x)`: 2⁻²¹ absolute inside [0.5, 2], else 3 ULP.
pub fn log(x: f64) -> Bound {
    if (0.5..=2.0).contains(&x) {
        Bound::Abs(2f64.powi(-21))
    } else {
        Bound::Ulps(3.0)
    }
}

/// `inversesqrt`: 2 ULP.
pub fn inversesqrt() -> Bound {
    Bound::Ulps(2.0)
}

/// `x / y`: 2.5 ULP for |y| in [2⁻¹²⁶, 2¹²⁶], nothing outside.
pub fn division(y: f64) -> Bound {
    if (2f64.powi(-126)..=2f64.powi(126)).contains(&y.abs()) {
        Bound::Ulps(2.5)
    } else {
        Bound::None
    }
}

/// `pow(x, y)`, inherited from `exp2(y × log2(x))` (x > 0).
pub fn pow(x: f64, y: f64) -> Bound {
    let l = x.log2();
    let el = log(x).allowed(l).unwrap_or(0.0);
    let (a, b) = (y * (l - el), y * (l + el));
    let (ulo, uhi) = rounded(a.min(b), a.max(b));
    let lo = ulo.exp2();
    let hi = uhi.exp2();
    let range = (
        lo - exp(ulo).allowed(lo).unwrap_or(0.0),
        hi + exp(uhi).allowed(hi).unwrap_or(0.0),
    );
    Bound::Inherited(spread(x.powf(y), range))
}

/// `sqrt(x)`, inherited from `1.0 / inversesqrt(x)` (x > 0).
pub fn sqrt(x: f64) -> Bound {
    let r = 1.0 / x.sqrt();
    let e = inversesqrt().allowed(r).unwrap_or(0.0);
    let (rlo, rhi) = (r - e, r + e);
    let (lo, hi) = (1.0 / rhi, 1.0 / rlo);
    let div = division(rlo);
    let range = (
        lo - div.allowed(lo).unwrap_or(0.0),
        hi + div.allowed(hi).unwrap_or(0.0),
    );
    Bound::Inherited(spread(x.sqrt(), range))
}

/// Component `i` of `normalize(v)`, inherited from `v × inversesqrt(dot(v, v))` (the dot
/// product inherits from three correctly rounded products and two correctly rounded sums).
pub fn normalize(v: [f64; 3], i: usize) -> Bound {
    let d: f64 = v.iter().map(|c| c * c).sum();
    let (dlo, dhi) = (d * (1.0 - EPS).powi(3), d * (1.0 + EPS).powi(3));
    let (rlo, rhi) = (1.0 / dhi.sqrt(), 1.0 / dlo.sqrt());
    let (rlo, rhi) = (
        rlo - inversesqrt().allowed(rlo).unwrap_or(0.0),
        rhi + inversesqrt().allowed(rhi).unwrap_or(0.0),
    );
    let (a, b) = (v[i] * rlo, v[i] * rhi);
    let range = rounded(a.min(b), a.max(b));
    Bound::Inherited(spread(v[i] / d.sqrt(), range))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ulp_follows_the_spec_definition() {
        assert_eq!(ulp32(1.5), f64::from(f32::EPSILON));
        assert_eq!(ulp32(1.0), f64::from(f32::EPSILON) / 2.0);
        assert_eq!(ulp32(-3.0), 2.0 * f64::from(f32::EPSILON));
        assert_eq!(ulp32(1e-40), 2f64.powi(-149));
        assert_eq!(ulps_of(ulp32(0.3) * 2.0, 0.3), 2.0);
    }

    #[test]
    fn bounds_follow_the_tables() {
        assert_eq!(sin_cos(3.0), Bound::Abs(2f64.powi(-11)));
        assert_eq!(sin_cos(3.2), Bound::None);
        assert_eq!(exp(-2.0), Bound::Ulps(7.0));
        assert_eq!(log(1.5), Bound::Abs(2f64.powi(-21)));
        assert_eq!(log(8.0), Bound::Ulps(3.0));
        assert_eq!(division(2f64.powi(127)), Bound::None);
        // Inherited bounds are some ULPs of the result where the formula is well conditioned
        // (pow(0.5, 2): log2's 2^-21 times 2, the rounded product, exp2's 7 ULP: 26 ULP of 0.25).
        for (b, exact) in [
            (sqrt(2.0), 2f64.sqrt()),
            (pow(0.5, 2.0), 0.25),
            (normalize([3.0, 4.0, 0.0], 0), 0.6),
        ] {
            let u = b.allowed(exact).unwrap() / ulp32(exact);
            assert!((2.0..40.0).contains(&u), "{b:?} at {exact}: {u} ulp");
        }
        // pow's bound grows with |y log2 x| (exp2's 3 + 2|u| ULP and log2's error times y).
        let small = pow(0.9, 2.0).allowed(0.81).unwrap() / ulp32(0.81);
        let big = pow(0.9, 200.0).allowed(0.9f64.powi(200)).unwrap() / ulp32(0.9f64.powi(200));
        assert!(big > 5.0 * small, "{small} {big}");
    }
}
