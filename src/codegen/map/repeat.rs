//! A repetition in the generated `map`: the own cell per repeated axis, then, where the child has
//! neighbours to check ([`crate::plan::repeat::ring`]), the union of its copies in one loop — visit
//! 0 the own copy, then the neighbour offsets found from its distance — as `cpu/repeat.rs`
//! evaluates it, in the same order of operations (`shaders/lib/warp_repeat_near.glsl`).

use glam::DVec3;

use super::{AXES, Gen};
use crate::plan::BIG;
use crate::plan::tree::{LNode, Near};

/// One repeated axis: index, name, period, 1/period literal, the own-cell expression and, for a
/// counted repetition, `(count − 1)/2`.
struct Axis {
    ax: usize,
    name: &'static str,
    period: f64,
    inv: String,
    cell: String,
    half: Option<f64>,
}

impl Gen<'_> {
    /// A repetition, unbounded or limited to `(half · 2 + 1)` copies per axis, with the
    /// neighbours its lowering checks.
    pub(super) fn repeat(
        &mut self,
        i: usize,
        period: DVec3,
        half: Option<DVec3>,
        near: Option<&Near<f64>>,
        child: &LNode<f64>,
        p: &str,
    ) -> (String, String) {
        let mut ring = near.map_or([0; 3], |n| [0, 1, 2].map(|a| n.ring[a] as u32));
        let axes = self.repeat_axes(period, half, p, &mut ring);
        self.includes.insert("warp_repeat_near.glsl");
        self.line(format!("PRECISE real3 c{i} = real3(0.0);"));
        for a in &axes {
            self.line(format!("c{i}.{} = {};", a.name, a.cell));
        }
        if ring == [0; 3] {
            self.copy_point(i, p, &axes, &ring, false);
            return self.node(child, &format!("p{i}"));
        }
        self.includes.insert("warp_far.glsl");
        let near = near.expect("a ring comes with its neighbour data");
        let (lo, hi) = (self.v(near.lo), self.v(near.hi));
        self.line(format!("PRECISE real d{i} = real(0.0);"));
        if self.track {
            self.line(format!("uint mid_{i} = 0u;"));
        }
        self.line(format!("PRECISE real w{i} = {};", self.s(BIG)));
        self.line(format!("ivec3 r0_{i} = ivec3(0);"));
        self.line(format!("ivec3 r1_{i} = ivec3(0);"));
        self.line(format!("int n{i} = 1;"));
        self.line(format!("for (int k{i} = 0; k{i} < n{i}; k{i}++) {{"));
        self.line(format!(
            "ivec3 j{i} = k{i} == 0 ? ivec3(0) : repeat_near_offset(k{i}, r0_{i}, r1_{i});"
        ));
        self.line(format!("if (k{i} > 0 && j{i} == ivec3(0)) continue;"));
        self.copy_point(i, p, &axes, &ring, true);
        self.line(format!(
            "if (k{i} > 0 && warp_box_distance(p{i}, {lo}, {hi}) >= d{i}) continue;"
        ));
        let (dc, mc) = self.node(child, &format!("p{i}"));
        if self.track {
            self.line(format!(
                "if (k{i} == 0 || {dc} < d{i}) {{ d{i} = {dc}; mid_{i} = {mc}; }}"
            ));
        } else {
            self.line(format!("if (k{i} == 0 || {dc} < d{i}) {{ d{i} = {dc}; }}"));
        }
        self.neighbour_ranges(i, p, &axes, &ring, &lo, &hi);
        self.line("}");
        self.line(format!("PRECISE real dr{i} = min(d{i}, w{i});"));
        let m = if self.track { format!("mid_{i}") } else { mc };
        (format!("dr{i}"), m)
    }

    /// The repeated axes (those whose period is positive in the marcher's precision, as the
    /// lowering tests it; the others get no ring).
    fn repeat_axes(
        &mut self,
        period: DVec3,
        half: Option<DVec3>,
        p: &str,
        ring: &mut [u32; 3],
    ) -> Vec<Axis> {
        let mut out = Vec::new();
        for (ax, name) in AXES.iter().enumerate() {
            let per = period[ax];
            if self.lit.conv(per) <= 0.0 {
                ring[ax] = 0;
                continue;
            }
            let inv = self.s(if per > 0.0 { 1.0 / per } else { 0.0 });
            let half = half.map(|h| h[ax]);
            let cell = match half {
                None => format!("repeat_cell({p}.{name}, {inv})"),
                Some(h) => {
                    let h2 = self.lit.conv(h) + self.lit.conv(h);
                    format!(
                        "repeat_cell_limited({p}.{name}, {inv}, {}, {})",
                        self.s(h),
                        self.s(h2)
                    )
                }
            };
            out.push(Axis {
                ax,
                name,
                period: per,
                inv,
                cell,
                half,
            });
        }
        out
    }

    /// `p{i}`: the point in the copy's frame (the own cell's, or with `neighbour` the cell
    /// `c + j` along the axes that have a ring).
    fn copy_point(&mut self, i: usize, p: &str, axes: &[Axis], ring: &[u32; 3], neighbour: bool) {
        self.line(format!("PRECISE real3 p{i} = {p};"));
        for a in axes {
            let name = a.name;
            let off = if neighbour && ring[a.ax] > 0 {
                format!("(c{i}.{name} + real(j{i}.{name}))")
            } else {
                format!("c{i}.{name}")
            };
            self.line(format!(
                "p{i}.{name} = {p}.{name} - {} * {off};",
                self.s(a.period)
            ));
        }
    }

    /// After the own copy (visit 0): the box distance along the axes without a ring, then each
    /// ring axis's neighbour range and the cap of the copies beyond (`repeat_axis_range`).
    fn neighbour_ranges(
        &mut self,
        i: usize,
        p: &str,
        axes: &[Axis],
        ring: &[u32; 3],
        lo: &str,
        hi: &str,
    ) {
        let big = self.s(BIG);
        self.line(format!("if (k{i} == 0) {{"));
        self.line(format!("    PRECISE real o{i} = real(0.0);"));
        for (ax, name) in AXES.iter().enumerate() {
            if ring[ax] == 0 {
                self.line(format!(
                    "    {{ PRECISE real g = max(max(({lo}).{name} - {p}.{name}, {p}.{name} - ({hi}).{name}), real(0.0)); o{i} = o{i} + g * g; }}"
                ));
            }
        }
        for a in axes.iter().filter(|a| ring[a.ax] > 0) {
            let name = a.name;
            let (kmin, kmax) = match a.half {
                None => (format!("-{big}"), big.clone()),
                Some(h) => (
                    format!("{} - c{i}.{name}", self.s(-h)),
                    format!("{} - c{i}.{name}", self.s(h)),
                ),
            };
            self.line(format!(
                "    {{ PRECISE real j0; PRECISE real j1; repeat_axis_range({p}.{name}, c{i}.{name}, {}, {}, ({lo}).{name}, ({hi}).{name}, {}, {kmin}, {kmax}, d{i}, o{i}, w{i}, j0, j1); r0_{i}.{name} = int(j0); r1_{i}.{name} = int(j1); }}",
                self.s(a.period),
                a.inv,
                self.s(f64::from(ring[a.ax])),
            ));
        }
        self.line(format!("    n{i} = 1 + repeat_near_count(r0_{i}, r1_{i});"));
        self.line("}");
    }
}
