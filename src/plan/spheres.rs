//! The exact spheres of a top too wide to unroll ([`super::march::MAX_TOP`]): a wall of spheres
//! at the top of the tree is intersected exactly, as a few are, through a BVH over their boxes —
//! each primary ray walks it (skip pointers, as the groups of [`super::cull`]), intersecting the
//! spheres of the leaves its segment up to the nearest hit so far reaches
//! (`Shader::march_primary` in `src/cpu/shade.rs`, `march_primary` of `src/codegen/primary.rs`).

use glam::DVec3;

use super::cull::{self, BvhNode};
use crate::scene::Aabb;

/// Fewest exact spheres walked through a BVH rather than unrolled, when the top has more than
/// [`super::march::MAX_TOP`] children.
pub const BVH_MIN: usize = 17;

/// One sphere of a [`SphereBvh`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Centre (world space).
    pub centre: DVec3,
    /// Radius.
    pub radius: f64,
    /// Material id of its surface.
    pub material: u32,
    /// Its position among the plan's exact children in tree order (a tie between two spheres
    /// goes to the smaller; one with an unrolled exact child to the unrolled one).
    pub order: u32,
}

/// Exact spheres in a BVH.
#[derive(Debug, Clone, PartialEq)]
pub struct SphereBvh {
    /// BVH nodes, depth-first; each box holds its spheres grown by [`margin`].
    pub nodes: Vec<BvhNode>,
    /// The spheres in leaf order.
    pub balls: Vec<Ball>,
}

/// How much a sphere's box is grown against rounding in the ray's slab test (the ray's own
/// reach, the hit epsilon at its origin, is added by the walk).
pub fn margin(b: &Ball) -> f64 {
    1e-4 * (1.0 + b.centre.abs().max_element() + b.radius.abs())
}

impl SphereBvh {
    /// The BVH of `balls`.
    pub fn new(balls: Vec<Ball>) -> SphereBvh {
        let boxes: Vec<Aabb> = balls
            .iter()
            .map(|b| Aabb::centred(DVec3::splat(b.radius + margin(b))).translated(b.centre))
            .collect();
        let (nodes, order) = cull::bvh(&boxes);
        let balls = order.into_iter().map(|i| balls[i]).collect();
        SphereBvh { nodes, balls }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::march::{Algorithm, MarchPlan, Rest};
    use crate::scene::Scene;
    use crate::scene::builder::{cuboid, plane, sphere, union};

    fn wall(n: usize, ball: bool) -> Scene {
        let items = (0..n).map(|i| {
            let p = [(i % 10) as f64, 0.5, (i / 10) as f64];
            if ball {
                sphere(0.3).translate(p)
            } else {
                cuboid([0.3, 0.3, 0.3]).translate(p)
            }
        });
        let root = union(items.chain([plane([0.0, 1.0, 0.0], 0.0)]));
        Scene::new(root).with_camera([4.5, 4.0, -8.0], [4.5, 0.0, 4.0], 50.0)
    }

    #[test]
    fn a_wall_of_spheres_is_intersected_exactly_through_a_bvh_and_other_walls_are_not_planned() {
        let s = wall(100, true);
        let plan = MarchPlan::new(&s, &s.analyse(), Algorithm::SceneAware).expect("planned");
        let bvh = plan.spheres.expect("the spheres in a BVH");
        assert_eq!(bvh.balls.len(), 100);
        // The plane stays unrolled; nothing is left to march.
        assert_eq!(plan.analytic.len(), 1);
        assert_eq!(plan.rest, Rest::Empty);
        // Every sphere once, each inside its leaf's box.
        let mut orders: Vec<u32> = bvh.balls.iter().map(|b| b.order).collect();
        orders.sort_unstable();
        assert_eq!(orders, (0..100).collect::<Vec<u32>>());
        for n in bvh.nodes.iter().filter(|n| n.is_leaf()) {
            for b in &bvh.balls[n.start as usize..n.end as usize] {
                let r = DVec3::splat(b.radius);
                assert!(
                    n.aabb.min.cmple(b.centre - r).all() && n.aabb.max.cmpge(b.centre + r).all()
                );
            }
        }
        // Sixteen spheres stay unrolled; a wall of boxes is left to culling, as before.
        let few = wall(15, true);
        let plan = MarchPlan::new(&few, &few.analyse(), Algorithm::SceneAware).expect("planned");
        assert!(plan.spheres.is_none() && plan.analytic.len() == 16);
        let boxes = wall(100, false);
        assert!(MarchPlan::new(&boxes, &boxes.analyse(), Algorithm::SceneAware).is_none());
    }
}
