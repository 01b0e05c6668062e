//! The walk of a primary ray through the exact spheres' BVH ([`crate::plan::spheres`]);
//! `march_primary` of `src/codegen/primary.rs` follows it in the same order of operations.

use super::analytic::{ExactHit, Surface, ray_sphere};
use super::slab::ray_box_span;
use crate::plan::spheres::SphereBvh;
use crate::plan::tree::GroupNode;
use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// One sphere of [`Spheres`]: centre, radius, material id, tree order.
#[derive(Debug, Clone, Copy)]
pub struct CBall<T> {
    /// Centre.
    pub c: V3<T>,
    /// Radius.
    pub r: T,
    /// Material id.
    pub mat: u32,
    /// Position among the exact children in tree order.
    pub order: u32,
}

/// A [`SphereBvh`] in the marcher's precision.
#[derive(Debug, Clone)]
pub struct Spheres<T> {
    /// BVH nodes (boxes capped as the kernel's data holds them).
    pub nodes: Vec<GroupNode<T>>,
    /// The spheres in leaf order.
    pub balls: Vec<CBall<T>>,
}

impl<T: Real> Spheres<T> {
    /// The BVH in precision `T`.
    pub fn of(s: &SphereBvh) -> Spheres<T> {
        Spheres {
            nodes: s
                .nodes
                .iter()
                .map(|n| GroupNode {
                    lo: V3::of(crate::plan::cull::capped(n.aabb.min)),
                    hi: V3::of(crate::plan::cull::capped(n.aabb.max)),
                    skip: n.skip,
                    start: n.start,
                    end: n.end,
                })
                .collect(),
            balls: s
                .balls
                .iter()
                .map(|b| CBall {
                    c: V3::of(b.centre),
                    r: T::of(b.radius),
                    mat: b.material,
                    order: b.order,
                })
                .collect(),
        }
    }

    /// The nearest exact hit of the ray: `best` (the unrolled exact children's)
    /// or a sphere's nearer one within `far`. A node is skipped where the ray's segment up to the
    /// best hit so far misses its box grown by `eps0` (where a sphere counts as hit at t = 0);
    /// a tie between spheres goes to the smaller tree order, one with an unrolled child to it.
    pub fn nearest(
        &self,
        ro: V3<T>,
        rd: V3<T>,
        eps0: T,
        far: T,
        mut best: Option<ExactHit<T>>,
    ) -> Option<ExactHit<T>> {
        let widen = T::of(1.001);
        let mut best_order = 0u32;
        let mut i = 0usize;
        while i < self.nodes.len() {
            let n = &self.nodes[i];
            let limit = best.map_or(far, |h| h.t);
            if ray_box_span(ro, rd, n.lo, n.hi, limit * widen, eps0 * widen).is_none() {
                i = n.skip as usize;
                continue;
            }
            for k in n.start as usize..n.end as usize {
                let b = &self.balls[k];
                let Some(t) = ray_sphere(ro, rd, b.c, b.r, eps0) else {
                    continue;
                };
                let nearer = match best {
                    None => true,
                    Some(h) => t < h.t || (t == h.t && b.order < best_order),
                };
                if t <= far && nearer {
                    best = Some(ExactHit {
                        t,
                        mat: b.mat,
                        surface: Surface::Ball(k),
                    });
                    best_order = b.order;
                }
            }
            i += 1;
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;
    use crate::plan::spheres::Ball;
    use crate::rng::Rng;

    /// The nearest sphere by brute force, with the walk's tie rule.
    fn brute(s: &Spheres<f32>, ro: V3<f32>, rd: V3<f32>, eps0: f32) -> Option<(f32, u32)> {
        let mut best: Option<(f32, u32, u32)> = None;
        for b in &s.balls {
            if let Some(t) = ray_sphere(ro, rd, b.c, b.r, eps0) {
                let nearer = best.is_none_or(|(te, _, o)| t < te || (t == te && b.order < o));
                if t <= 100.0 && nearer {
                    best = Some((t, b.mat, b.order));
                }
            }
        }
        best.map(|(t, m, _)| (t, m))
    }

    #[test]
    fn the_walk_finds_the_nearest_sphere_as_trying_every_one_does() {
        let mut rng = Rng::new(7);
        let balls: Vec<Ball> = (0..500)
            .map(|i| Ball {
                centre: DVec3::new(
                    rng.range(-10.0, 10.0),
                    rng.range(-1.0, 1.0),
                    rng.range(-10.0, 10.0),
                ),
                radius: rng.range(0.05, 0.8),
                material: i % 7,
                order: i,
            })
            .collect();
        let s = Spheres::<f32>::of(&SphereBvh::new(balls));
        let mut hits = 0;
        for _ in 0..4000 {
            let ro = V3::of(DVec3::new(
                rng.range(-12.0, 12.0),
                rng.range(-3.0, 6.0),
                rng.range(-14.0, -9.0),
            ));
            let target = DVec3::new(
                rng.range(-10.0, 10.0),
                rng.range(-1.5, 1.5),
                rng.range(-10.0, 10.0),
            );
            let rd = (V3::of(target) - ro).normalize();
            let eps0 = 1e-4;
            let walked = s.nearest(ro, rd, eps0, 100.0, None).map(|h| (h.t, h.mat));
            assert_eq!(
                walked,
                brute(&s, ro, rd, eps0),
                "ray from {ro:?} along {rd:?}"
            );
            hits += usize::from(walked.is_some());
        }
        assert!(hits > 1000, "{hits} of 4000 rays hit");
    }
}
