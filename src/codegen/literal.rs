//! Scene parameters as GLSL literals, converted exactly as the CPU reference converts them
//! ([`crate::precision::real::Real::of`]): f32 values print as the shortest decimal that round-trips
//! (checked through the f64 parse glslang performs), f64 values with the `lf` suffix.

use glam::DVec3;

use crate::precision::Precision;

/// Literal formatting for one precision.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Lit(pub Precision);

impl Lit {
    /// The GLSL vec4 type of the precision (`vec4`, `dvec4`): an element of the scene data.
    pub fn v4(self) -> &'static str {
        match self.0 {
            Precision::F32 => "vec4",
            Precision::F64 => "dvec4",
        }
    }

    /// The value `v` as the kernel's precision sees it (`T::of(v)`, widened back to f64).
    pub fn conv(self, v: f64) -> f64 {
        self.0.round(v)
    }

    /// The scalar literal of `T::of(v)`.
    pub fn s(self, v: f64) -> String {
        match self.0 {
            Precision::F32 => f32_literal(v as f32),
            Precision::F64 => f64_literal(v),
        }
    }

    /// A `real3(x, y, z)` constructor of `V3::of(v)`.
    pub fn v3(self, v: DVec3) -> String {
        format!("real3({}, {}, {})", self.s(v.x), self.s(v.y), self.s(v.z))
    }
}

/// A GLSL float literal that glslang parses to exactly `x`. glslang reads a literal as a double
/// and rounds it to float; the shortest round-trip decimal of `x` is used when that path gives `x`
/// back, else the exact decimal of `x` as a double. Infinities and NaN become constant divisions.
pub fn f32_literal(x: f32) -> String {
    if x.is_nan() {
        return "(0.0 / 0.0)".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            "(1.0 / 0.0)"
        } else {
            "(-1.0 / 0.0)"
        }
        .to_string();
    }
    let short = format!("{x:?}");
    let back = short.parse::<f64>().map(|d| d as f32);
    if back.is_ok_and(|b| b.to_bits() == x.to_bits()) {
        short
    } else {
        format!("{:?}", f64::from(x))
    }
}

/// A GLSL double literal (`lf` suffix) of exactly `x`.
pub fn f64_literal(x: f64) -> String {
    if x.is_nan() {
        return "(0.0lf / 0.0lf)".to_string();
    }
    if x.is_infinite() {
        return if x > 0.0 {
            "(1.0lf / 0.0lf)"
        } else {
            "(-1.0lf / 0.0lf)"
        }
        .to_string();
    }
    format!("{x:?}lf")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn f32_literals_round_trip() {
        for v in [
            0.1f32,
            1.0,
            -0.5,
            1e-5,
            1e30,
            f32::MIN_POSITIVE,
            f32::MAX,
            1e-45,
            -0.0,
        ] {
            let s = f32_literal(v);
            assert!(s.contains('.') || s.contains('e'), "{s}");
            let back = s.parse::<f64>().unwrap() as f32;
            assert_eq!(back.to_bits(), v.to_bits(), "{s}");
        }
        assert_eq!(f32_literal(0.1), "0.1");
        assert_eq!(f32_literal(2.0), "2.0");
    }

    #[test]
    fn f64_literals_round_trip() {
        for v in [
            0.1f64,
            1.0,
            -0.5,
            1e-5,
            1e300,
            f64::MIN_POSITIVE,
            0.30000000000000004,
        ] {
            let s = f64_literal(v);
            let back = s.trim_end_matches("lf").parse::<f64>().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{s}");
        }
        assert_eq!(f64_literal(0.5), "0.5lf");
    }
}
