//! Exact ray intersections of the top children the march plan intersects in closed form
//! ([`crate::plan::march`]); `shaders/lib/analytic_{plane,sphere,box}.glsl` follow these in the
//! same order of operations. Each returns the `t` where the ray `ro + t·rd` (unit `rd`) first
//! enters the solid, `0` when `ro` is already within `eps0` of it or inside (as the march stops
//! at its first sample), or `None` when it never does. A hit on one of them is shaded with the
//! shape's own normal ([`CShape::normal`]; `sphere_normal` and `box_normal` in the same GLSL files), not the field's
//! finite differences.

use crate::plan::march::Shape;
use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// Which exact surface a primary ray's nearest exact hit lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Surface {
    /// The plan's unrolled exact child `i` ([`crate::plan::march::MarchPlan::analytic`]).
    Analytic(usize),
    /// Sphere `i` (leaf order) of the wall's BVH ([`super::spheres::Spheres::balls`]).
    Ball(usize),
}

/// The nearest exact hit of a primary ray so far: where, the material, and the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExactHit<T> {
    /// Distance along the ray.
    pub t: T,
    /// Material id of the surface.
    pub mat: u32,
    /// The surface hit.
    pub surface: Surface,
}

/// The unit normal of a sphere at `p`, `(p − c) / |p − c|`, or `None` where that is degenerate
/// (`p` at the centre: a squared length not above the smallest normal number, or infinite).
/// `sphere_normal` of analytic_sphere.glsl.
pub fn sphere_normal<T: Real>(p: V3<T>, c: V3<T>) -> Option<V3<T>> {
    let g = p - c;
    let len2 = g.dot(g);
    if len2 > T::min_positive_value() && len2.is_finite() {
        Some(g * (T::one() / len2.sqrt()))
    } else {
        None
    }
}

/// The outward normal of the box `|rows · (p − c)| ≤ half` at `p`: the row of the axis whose
/// `|q_i| − half_i` is largest (ties to the first), signed as `q_i` (`q = rows · (p − c)`).
/// `box_normal` of analytic_box.glsl.
fn box_normal<T: Real>(p: V3<T>, c: V3<T>, rows: &[V3<T>; 3], half: V3<T>) -> V3<T> {
    let w = p - c;
    let q = V3::new(rows[0].dot(w), rows[1].dot(w), rows[2].dot(w));
    let a = q.abs() - half;
    let mut i = 0;
    if a.y > a[i] {
        i = 1;
    }
    if a.z > a[i] {
        i = 2;
    }
    if q[i] < T::zero() { -rows[i] } else { rows[i] }
}

/// The first entry of the ray into a shape (see the module documentation).
pub fn intersect<T: Real>(shape: &CShape<T>, ro: V3<T>, rd: V3<T>, eps0: T) -> Option<T> {
    match shape {
        CShape::Plane { n, offset } => ray_plane(ro, rd, *n, *offset, eps0),
        CShape::Sphere { c, r } => ray_sphere(ro, rd, *c, *r, eps0),
        CShape::Cuboid { c, rows, half } => ray_box(ro, rd, *c, rows, *half, eps0),
    }
}

/// The half-space `dot(p, n) + offset ≤ 0`.
fn ray_plane<T: Real>(ro: V3<T>, rd: V3<T>, n: V3<T>, offset: T, eps0: T) -> Option<T> {
    let d0 = ro.dot(n) + offset;
    if d0 < eps0 {
        return Some(T::zero());
    }
    let den = rd.dot(n);
    if den >= T::zero() {
        return None;
    }
    Some(-d0 / den)
}

/// The ball `|p − c| ≤ r`: `t = −b − sqrt(r² − |oc − b·rd|²)`, `b = oc·rd`.
pub(super) fn ray_sphere<T: Real>(ro: V3<T>, rd: V3<T>, c: V3<T>, r: T, eps0: T) -> Option<T> {
    let oc = ro - c;
    if oc.length() - r < eps0 {
        return Some(T::zero());
    }
    let b = oc.dot(rd);
    if b >= T::zero() {
        return None;
    }
    let h = oc - rd * b;
    let disc = r * r - h.dot(h);
    if disc < T::zero() {
        return None;
    }
    Some((-b - disc.sqrt()).max(T::zero()))
}

/// The box `|rows · (p − c)| ≤ half` (slab test in the box's frame).
fn ray_box<T: Real>(
    ro: V3<T>,
    rd: V3<T>,
    c: V3<T>,
    rows: &[V3<T>; 3],
    half: V3<T>,
    eps0: T,
) -> Option<T> {
    let w = ro - c;
    let lo = V3::new(rows[0].dot(w), rows[1].dot(w), rows[2].dot(w));
    let ld = V3::new(rows[0].dot(rd), rows[1].dot(rd), rows[2].dot(rd));
    let q = lo.abs() - half;
    let zero = T::zero();
    let outside = V3::new(q.x.max(zero), q.y.max(zero), q.z.max(zero)).length();
    let inside = q.x.max(q.y.max(q.z)).min(zero);
    if outside + inside < eps0 {
        return Some(zero);
    }
    let mut t0 = zero;
    let mut t1 = T::of(crate::plan::BIG);
    for i in 0..3 {
        if ld[i] == zero {
            if lo[i].abs() > half[i] {
                return None;
            }
        } else {
            let inv = T::one() / ld[i];
            let ta = (-half[i] - lo[i]) * inv;
            let tb = (half[i] - lo[i]) * inv;
            t0 = t0.max(ta.min(tb));
            t1 = t1.min(ta.max(tb));
        }
    }
    if t0 > t1 { None } else { Some(t0) }
}

/// A top child intersected exactly ([`crate::plan::march::Analytic`]), in the marcher's
/// precision.
#[derive(Debug, Clone, Copy)]
#[allow(missing_docs)]
pub enum CShape<T> {
    Plane {
        n: V3<T>,
        offset: T,
    },
    Sphere {
        c: V3<T>,
        r: T,
    },
    Cuboid {
        c: V3<T>,
        rows: [V3<T>; 3],
        half: V3<T>,
    },
}

impl<T: Real> CShape<T> {
    /// The shape's outward unit normal at a point `p` of its surface (any point for a plane),
    /// `None` where it is degenerate (a sphere's centre).
    pub fn normal(&self, p: V3<T>) -> Option<V3<T>> {
        match self {
            CShape::Plane { n, .. } => Some(*n),
            CShape::Sphere { c, .. } => sphere_normal(p, *c),
            CShape::Cuboid { c, rows, half } => Some(box_normal(p, *c, rows, *half)),
        }
    }

    /// The shape in the marcher's precision.
    pub(super) fn of(s: &Shape) -> CShape<T> {
        match *s {
            Shape::Plane { normal, offset } => CShape::Plane {
                n: V3::of(normal),
                offset: T::of(offset),
            },
            Shape::Sphere { centre, radius } => CShape::Sphere {
                c: V3::of(centre),
                r: T::of(radius),
            },
            Shape::Cuboid { centre, rows, half } => CShape::Cuboid {
                c: V3::of(centre),
                rows: rows.map(V3::of),
                half: V3::of(half),
            },
        }
    }
}
