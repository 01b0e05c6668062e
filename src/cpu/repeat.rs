//! A repetition as the union of its copies. Evaluating only the copy of the point's own cell is
//! right only for a child centred in its cell and symmetric about the cell's planes: a child off
//! its centre, asymmetric (a rotated box) or wider than its cell has a neighbouring copy nearer
//! than its own, so the own copy's distance overestimates the union's, rays step into and through
//! copies, and overlapping copies are cut at the cell walls. So after the own copy, the
//! neighbouring copies that can be nearer are evaluated too (the generated kernel's
//! `warp_repeat_near.glsl` follows these functions in the same order of operations):
//!
//! - per repeated axis i, with the child's box `[lo, hi]` and the own cell c, the copies
//!   `c + j` whose interval `[lo + P(c + j), hi + P(c + j)]` comes within the own copy's
//!   distance f of the point ([`axis_range`]), at most [`crate::plan::repeat::ring`] cells either side;
//! - of those, in z, y, x order, each copy whose box is nearer than the best distance so far
//!   (the box distance is a lower bound of the copy's distance, so a copy whose box is farther
//!   cannot be the minimum);
//! - copies beyond the ring, which cannot be evaluated, bound the result: it is at most the
//!   distance to the nearest beyond-ring interval (combined with the box distance along the
//!   axes without neighbours), which the choice of the ring keeps at least half a period and
//!   above the values a smooth blend or rounding above can turn into a surface (a cap below
//!   them would move the blended surface).
//!
//! The result is the minimum over every copy whose distance could be below it, capped by a
//! lower bound of the rest: a lower bound of the union's distance, with the union's sign. A child
//! unbounded along a repeated axis (no box to choose neighbours by) keeps the own copy only along
//! that axis.

use super::sample::{Sample, box_d2};
use crate::plan::BIG;
use crate::plan::tree::Near;
use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// The range `[j0, j1]` of neighbour offsets along one axis (see the module documentation) for
/// coordinate `x`, own cell `c`, period `per` (`inv` = 1/per), child interval `[lo, hi]`, ring
/// `n`, existing offsets `[kmin, kmax]` and own distance `f`; lowers `w` to the distance of the
/// nearest beyond-ring copy on a side where one exists and may be within f (`other2`: the
/// squared box distance along the axes without neighbours).
#[allow(clippy::too_many_arguments)]
pub fn axis_range<T: Real>(
    x: T,
    c: T,
    per: T,
    inv: T,
    lo: T,
    hi: T,
    n: T,
    kmin: T,
    kmax: T,
    f: T,
    other2: T,
    w: &mut T,
) -> (T, T) {
    let one = T::one();
    let zero = T::zero();
    let a = ((x - hi - f) * inv - c).ceil();
    let b = ((x - lo + f) * inv - c).floor();
    if a < -n && kmin < -n {
        let g = (x - (hi + per * (c - n - one))).max(zero);
        *w = w.min((g * g + other2).sqrt());
    }
    if b > n && kmax > n {
        let g = (lo + per * (c + n + one) - x).max(zero);
        *w = w.min((g * g + other2).sqrt());
    }
    (a.max(-n).max(kmin), b.min(n).min(kmax))
}

/// The union of a repetition's copies at p (see the module documentation): `own` is the own
/// copy's sample, `cell` the own cell, `half` the `(count − 1)/2` of a counted repetition,
/// `eval` the child.
#[allow(clippy::too_many_arguments)]
pub fn union_of_copies<T: Real>(
    near: &Near<T>,
    period: V3<T>,
    inv: V3<T>,
    half: Option<&V3<T>>,
    cell: V3<T>,
    p: V3<T>,
    own: Sample<T>,
    eval: impl Fn(V3<T>) -> Sample<T>,
) -> Sample<T> {
    let zero = T::zero();
    let one = T::one();
    let big = T::of(BIG);
    let mut other2 = zero;
    for i in 0..3 {
        if near.ring[i] == zero {
            let g = (near.lo[i] - p[i]).max(p[i] - near.hi[i]).max(zero);
            other2 = other2 + g * g;
        }
    }
    let mut w = big;
    let mut range = [(zero, zero); 3];
    for (i, r) in range.iter_mut().enumerate() {
        if near.ring[i] > zero {
            let (kmin, kmax) = match half {
                None => (-big, big),
                Some(h) => (-h[i] - cell[i], h[i] - cell[i]),
            };
            *r = axis_range(
                p[i],
                cell[i],
                period[i],
                inv[i],
                near.lo[i],
                near.hi[i],
                near.ring[i],
                kmin,
                kmax,
                own.d,
                other2,
                &mut w,
            );
        }
    }
    let mut best = own;
    let mut jz = range[2].0;
    while jz <= range[2].1 {
        let mut jy = range[1].0;
        while jy <= range[1].1 {
            let mut jx = range[0].0;
            while jx <= range[0].1 {
                if !(jx == zero && jy == zero && jz == zero) {
                    let j = V3::new(jx, jy, jz);
                    let mut q = p;
                    for i in 0..3 {
                        if near.ring[i] > zero {
                            q[i] = p[i] - period[i] * (cell[i] + j[i]);
                        } else if period[i] > zero {
                            q[i] = p[i] - period[i] * cell[i];
                        }
                    }
                    if box_d2(q, near.lo, near.hi).sqrt() < best.d {
                        let e = eval(q);
                        if e.d < best.d {
                            best = e;
                        }
                    }
                }
                jx = jx + one;
            }
            jy = jy + one;
        }
        jz = jz + one;
    }
    Sample {
        d: best.d.min(w),
        mat: best.mat,
    }
}
