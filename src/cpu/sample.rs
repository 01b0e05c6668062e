//! What a distance field returns at a point, and the box distance its bounds are tested with:
//! the two things [`super::sdf`] and [`super::repeat`] both need, kept apart from either so
//! that neither imports the other for them.

use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// A distance sample: signed distance and the material id of the nearest surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sample<T> {
    /// Signed distance (negative inside).
    pub d: T,
    /// Material id.
    pub mat: u32,
}

/// Squared distance from p to the box [lo, hi] (0 inside) (`cull_box_d2`).
pub fn box_d2<T: Real>(p: V3<T>, lo: V3<T>, hi: V3<T>) -> T {
    let zero = T::zero();
    let q = V3::new(
        (lo.x - p.x).max(p.x - hi.x).max(zero),
        (lo.y - p.y).max(p.y - hi.y).max(zero),
        (lo.z - p.z).max(p.z - hi.z).max(zero),
    );
    q.dot(q)
}
