//! The plan of a repetition evaluated as the union of its copies (`cpu/repeat.rs` evaluates it,
//! `codegen/map/repeat.rs` emits it): how many neighbouring cells either side of the point's own
//! cell can hold a copy that matters.

use glam::DVec3;

use crate::scene::Aabb;

/// Most neighbouring cells either side on one axis: a child wider than this many periods is
/// bounded beyond them by the cap (a phantom surface can appear where its far copies overlap).
pub const RING_MAX: u32 = 8;

/// The neighbouring cells either side of the own cell that a repetition evaluates along each axis
/// (0 where the axis is not repeated or the child is unbounded along it): enough that every copy
/// beyond lies at least `m = max(P/2, hi_w)` away along the axis, `hi_w` the upper end of the
/// repetition's value window ([`crate::scene::analysis::value_window`]), so that the cap those
/// copies put on the result is never below a value a smooth blend, rounding or shell above could
/// turn into a surface: `n = ceil(max(m + hi, m − lo) / P − ½)`, at least 1, at most
/// [`RING_MAX`] (a point in its own cell is within P/2 of the cell's centre, and the first copy
/// beyond starts `P·(n + 1) + lo` from it).
pub fn ring(period: DVec3, child: &Aabb, window_hi: f64) -> [u32; 3] {
    [0, 1, 2].map(|i| {
        let (lo, hi, p) = (child.min[i], child.max[i], period[i]);
        if p.is_nan() || p <= 0.0 || !lo.is_finite() || !hi.is_finite() {
            return 0;
        }
        let m = (0.5 * p).max(window_hi);
        let n = ((m + hi).max(m - lo) / p - 0.5).ceil();
        (n.max(1.0) as u32).min(RING_MAX)
    })
}
