//! The march's distance `map_march` ([`crate::plan::march`]): the tree with its top unions
//! replaced by `MarchUnion`s of `src/cpu/sdf.rs` (each child's distance times its own `1 / L`,
//! costly children behind their bounds, exact children left out), in the same order.

use std::fmt::Write as _;

use super::{DataAt, Gen};
use crate::plan::cull::capped;
use crate::plan::spheres::SphereBvh;
use crate::plan::tree::{Bound, MarchUnion};

impl Gen<'_> {
    /// The exact spheres' BVH in the scene data (`march_primary` walks it): nodes (lo, skip),
    /// (hi, 8 · start + count); spheres (centre, radius), (material, tree order, 0, 0). Returns
    /// where the nodes and the spheres lie, or `None` when they do not fit.
    pub(super) fn sphere_data(&mut self, s: &SphereBvh) -> Option<(DataAt, DataAt)> {
        let boxes = s.nodes.iter().map(|n| {
            let (lo, hi) = (capped(n.aabb.min), capped(n.aabb.max));
            (lo, hi, n.skip, n.start, n.end)
        });
        let nodes = super::group::bvh_data(boxes, s.nodes.len());
        let mut balls = Vec::with_capacity(s.balls.len() * 8);
        for b in &s.balls {
            let c = b.centre;
            balls.extend([c.x, c.y, c.z, b.radius]);
            balls.extend([f64::from(b.material), f64::from(b.order), 0.0, 0.0]);
        }
        let saved = self.data_mark();
        let nodes_at = self.alloc(s.nodes.len() * 2)?;
        self.data[nodes_at.0].extend_from_slice(&nodes);
        let Some(balls_at) = self.alloc(s.balls.len() * 2) else {
            self.data_rollback(&saved);
            return None;
        };
        self.data[balls_at.0].extend_from_slice(&balls);
        Some((nodes_at, balls_at))
    }

    /// The guard test of a child: true where its bound (times `l`) does not exceed `thr`.
    fn march_guard(&self, b: &Bound<f64>, p: &str, thr: &str) -> String {
        format!("!{}", self.cull_test(b, p, thr))
    }

    /// A top union of the march (`march_union` in src/cpu/sdf.rs).
    pub(super) fn march_union(
        &mut self,
        i: usize,
        u: &MarchUnion<f64>,
        p: &str,
    ) -> (String, String) {
        let rel = self.culled_start(i, u.first_mat, u.scale, p);
        let track = self.track;
        for c in &u.parts {
            match &c.guard {
                None => self.line("{"),
                Some(b) => {
                    let l = self.s(c.lipschitz);
                    self.line(format!("PRECISE real g{} = t{i} * {l};", c.order));
                    let test = self.march_guard(b, p, &format!("g{}", c.order));
                    self.line(format!("CULL_WHERE({test}) {{"));
                }
            }
            let (dc, mc) = self.node(&c.node, p);
            let e = format!("e{}", c.order);
            self.line(format!(
                "    PRECISE real {e} = {dc} * {};",
                self.s(c.inv_lipschitz)
            ));
            let mut take = String::new();
            if track {
                let _ = write!(
                    take,
                    "if ({e} < d{i} || ({e} == d{i} && {node}u < idx_{i})) {{ d{i} = {e}; mid_{i} = {mc}; idx_{i} = {node}u; ",
                    node = c.order
                );
            } else {
                let _ = write!(take, "if ({e} < d{i}) {{ d{i} = {e}; ");
            }
            let _ = write!(take, "t{i} = cull_threshold(d{i}, m{i}, {rel}); }}");
            self.line(format!("    {take}"));
            self.line("}");
        }
        let m = if track {
            format!("mid_{i}")
        } else {
            format!("{}u", u.first_mat)
        };
        (format!("d{i}"), m)
    }
}
