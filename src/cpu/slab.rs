//! The slab test of a ray against an axis-aligned box: where primary rays enter and leave the
//! scene's bounds (`shaders/lib/ray_bounds.glsl` follows these functions in the same order of
//! operations).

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
