//! The slab test of a ray against an axis-aligned box: where primary rays enter and leave the
//! scene's bounds; and the clip of a span to a cylinder about an axis-parallel line, where they
//! enter and leave a twisted or bent rest's ([`crate::plan::cylinder`]).
//! `shaders/lib/ray_bounds.glsl` and `shaders/lib/ray_cylinder.glsl` follow these functions in the
//! same order of operations.

use crate::plan::cylinder::MIN_SIN2;
use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// Where the segment `ro + t·rd`, `t ∈ [0, far]`, enters and leaves the box [lo, hi] grown by
/// `grow` on every side: `None` when it misses the box (`ray_box_span` in
/// `shaders/lib/ray_bounds.glsl`, the same slab test as [`ray_box_exit`]).
pub fn ray_box_span<T: Real>(
    ro: V3<T>,
    rd: V3<T>,
    lo: V3<T>,
    hi: V3<T>,
    far: T,
    grow: T,
) -> Option<(T, T)> {
    let mut t0 = T::zero();
    let mut t1 = far;
    for i in 0..3 {
        let a = lo[i] - grow;
        let b = hi[i] + grow;
        if rd[i] == T::zero() {
            if ro[i] < a || ro[i] > b {
                return None;
            }
        } else {
            let inv = T::one() / rd[i];
            let ta = (a - ro[i]) * inv;
            let tb = (b - ro[i]) * inv;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t0 > t1 { None } else { Some((t0, t1)) }
}

/// Where the segment `ro + t·rd`, `t ∈ [0, far]`, leaves the box [lo, hi] grown by `grow` on
/// every side: `None` when it misses the box (slab test; `ray_box_exit` in
/// `shaders/lib/ray_bounds.glsl`).
pub fn ray_box_exit<T: Real>(
    ro: V3<T>,
    rd: V3<T>,
    lo: V3<T>,
    hi: V3<T>,
    far: T,
    grow: T,
) -> Option<T> {
    ray_box_span(ro, rd, lo, hi, far, grow).map(|(_, t1)| t1)
}

/// A cylinder about a line parallel to a coordinate axis in the marcher's precision
/// ([`crate::plan::cylinder::Cylinder`]).
#[derive(Debug, Clone, Copy)]
pub struct CCylinder<T> {
    /// The two coordinate axes across its axis.
    pub plane: (usize, usize),
    /// Where its axis crosses them.
    pub centre: (T, T),
    /// Its radius.
    pub radius: T,
}

impl<T: Real> CCylinder<T> {
    /// The cylinder in precision `T`.
    pub fn of(c: &crate::plan::cylinder::Cylinder) -> Self {
        CCylinder {
            plane: c.plane,
            centre: (T::of(c.centre.0), T::of(c.centre.1)),
            radius: T::of(c.radius),
        }
    }
}

/// The span `[t0, t1]` of the ray `ro + t·rd` clipped to where it is within `radius + grow` of
/// the cylinder's axis: `None` when it never is, the span as it was when the ray is nearly
/// parallel to the axis ([`MIN_SIN2`]) or a value is not a number. Measured from the
/// ray's closest approach to the axis (`tc`, where its distance `|q|` is taken from the point,
/// not from the quadratic's coefficients, which cancel for far eyes); `ray_cylinder_clip` in
/// `shaders/lib/ray_cylinder.glsl`.
pub fn ray_cylinder_clip<T: Real>(
    ro: V3<T>,
    rd: V3<T>,
    c: &CCylinder<T>,
    grow: T,
    (t0, t1): (T, T),
) -> Option<(T, T)> {
    let (i, j) = c.plane;
    let oa = ro[i] - c.centre.0;
    let ob = ro[j] - c.centre.1;
    let a = rd[i] * rd[i] + rd[j] * rd[j];
    if a < T::of(MIN_SIN2) || a.is_nan() {
        return Some((t0, t1));
    }
    let inv = T::one() / a;
    let tc = -(oa * rd[i] + ob * rd[j]) * inv;
    let qa = oa + rd[i] * tc;
    let qb = ob + rd[j] * tc;
    let r = c.radius + grow;
    let h2 = (r * r - (qa * qa + qb * qb)) * inv;
    if h2 < T::zero() {
        return None;
    }
    if h2.is_nan() {
        return Some((t0, t1));
    }
    let h = h2.sqrt();
    let (c0, c1) = (t0.max(tc - h), t1.min(tc + h));
    if c0 > c1 { None } else { Some((c0, c1)) }
}
