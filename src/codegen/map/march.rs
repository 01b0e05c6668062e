//! The march's distance `map_march` ([`crate::plan::march`]): the tree with its top unions
//! replaced by `MarchUnion`s of `src/cpu/sdf.rs` (each child's distance times its own `1 / L`,
//! costly children behind their bounds, exact children left out), in the same order.

use std::fmt::Write as _;

use super::Gen;
use crate::plan::tree::{Bound, MarchUnion};

impl Gen<'_> {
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
