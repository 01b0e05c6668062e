//! The scene's distance function as GLSL: `Sample map(real3 p0)`, straight-line code generated
//! from the tree in the pre-order of [`crate::scene::Analysis::nodes`], each parameter baked in
//! as a literal converted as [`crate::cpu::program::Program`] converts it, each node following
//! its formula in `src/cpu/sdf.rs`. Material ids are tracked per node (`mid_N` variables) only
//! when asked to; otherwise the single material is a constant of the result.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use glam::DVec3;

use super::literal::Lit;
use crate::cpu::program::inverse_rotation_rows;
use crate::scene::analysis::{bend_stretch, shear_norm};
use crate::scene::{Analysis, Node};

/// The generated distance function and what it needs.
#[derive(Debug, Clone)]
pub struct MapCode {
    /// The GLSL of `map`.
    pub code: String,
    /// Library files the code calls into.
    pub includes: BTreeSet<&'static str>,
    /// True when sin/cos are used (twist, bend, displace).
    pub trig: bool,
    /// Material ids of the leaves, in the order first met.
    pub leaf_materials: Vec<u32>,
}

struct Gen<'a> {
    analysis: &'a Analysis,
    lit: Lit,
    track: bool,
    body: String,
    index: usize,
    includes: BTreeSet<&'static str>,
    trig: bool,
    leaf_materials: Vec<u32>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// Generates `map` for a scene tree; `track` keeps per-node material ids.
pub fn generate_map(root: &Node, analysis: &Analysis, lit: Lit, track: bool) -> MapCode {
    let mut g = Gen {
        analysis,
        lit,
        track,
        body: String::new(),
        index: 0,
        includes: BTreeSet::new(),
        trig: false,
        leaf_materials: Vec::new(),
    };
    let (d, m) = g.node(root, "p0");
    let mat = if track {
        m
    } else {
        format!("{}u", g.leaf_materials.first().copied().unwrap_or(0))
    };
    let mut code = String::new();
    code.push_str("// The scene's distance and nearest material (src/cpu/sdf.rs eval).\n");
    code.push_str("Sample map(real3 p0) {\n");
    code.push_str(&g.body);
    let _ = writeln!(code, "    return Sample({d}, {mat});");
    code.push_str("}\n");
    MapCode {
        code,
        includes: g.includes,
        trig: g.trig,
        leaf_materials: g.leaf_materials,
    }
}

impl Gen<'_> {
    fn line(&mut self, s: impl AsRef<str>) {
        self.body.push_str("    ");
        self.body.push_str(s.as_ref());
        self.body.push('\n');
    }

    fn s(&self, v: f64) -> String {
        self.lit.s(v)
    }

    fn v3(&self, v: DVec3) -> String {
        self.lit.v3(v)
    }

    /// A primitive: `real dN = call;` with the leaf's material literal.
    fn leaf(&mut self, i: usize, mat: u32, call: String, file: &'static str) -> (String, String) {
        self.includes.insert(file);
        if !self.leaf_materials.contains(&mat) {
            self.leaf_materials.push(mat);
        }
        self.line(format!("PRECISE real d{i} = {call};"));
        (format!("d{i}"), format!("{mat}u"))
    }

    /// A fold over children (union, intersection, smooth union, smooth intersection).
    fn fold(&mut self, i: usize, children: &[Node], p: &str, op: Fold) -> (String, String) {
        let Some((first, rest)) = children.split_first() else {
            // Validation rejects empty lists; stay compilable with an empty (far) result.
            self.line(format!(
                "PRECISE real d{i} = {};",
                self.s(crate::cpu::program::BIG)
            ));
            return (format!("d{i}"), "0u".to_string());
        };
        let (d0, m0) = self.node(first, p);
        self.line(format!("PRECISE real d{i} = {d0};"));
        if self.track {
            self.line(format!("uint mid_{i} = {m0};"));
        }
        for c in rest {
            let (dc, mc) = self.node(c, p);
            let track = self.track;
            match op {
                Fold::Min | Fold::Max => {
                    let cmp = if op == Fold::Min { "<" } else { ">" };
                    if track {
                        self.line(format!(
                            "if ({dc} {cmp} d{i}) {{ d{i} = {dc}; mid_{i} = {mc}; }}"
                        ));
                    } else {
                        self.line(format!("if ({dc} {cmp} d{i}) {{ d{i} = {dc}; }}"));
                    }
                }
                Fold::SmoothMin(k) | Fold::SmoothMax(k) => {
                    let f = if matches!(op, Fold::SmoothMin(_)) {
                        "smooth_min"
                    } else {
                        "smooth_max"
                    };
                    let k = self.s(k);
                    self.line("{");
                    self.line(format!("    PRECISE real h = {f}_h(d{i}, {dc}, {k});"));
                    self.line(format!("    d{i} = {f}_d(d{i}, {dc}, {k}, h);"));
                    if track {
                        self.line(format!("    mid_{i} = h >= real(0.5) ? mid_{i} : {mc};"));
                    }
                    self.line("}");
                }
            }
        }
        let m = if self.track { format!("mid_{i}") } else { m0 };
        (format!("d{i}"), m)
    }

    /// Emits node `n` evaluated at the point variable `p`; returns (distance variable, material
    /// expression).
    fn node(&mut self, n: &Node, p: &str) -> (String, String) {
        let i = self.index;
        self.index += 1;
        let info = &self.analysis.nodes[i];
        let mat = info.material;
        let reach = info.reach;
        if !matches!(n, Node::Material { .. }) {
            let path = info.path.clone();
            self.line(format!("// {path}"));
        }
        match n {
            Node::Sphere { radius } => {
                let call = format!("sd_sphere({p}, {})", self.s(*radius));
                self.leaf(i, mat, call, "sdf_sphere.glsl")
            }
            Node::Cuboid { half, rounding } => {
                let call = format!(
                    "sd_box({p}, {}, {})",
                    self.v3(*half - DVec3::splat(*rounding)),
                    self.s(*rounding)
                );
                self.leaf(i, mat, call, "sdf_box.glsl")
            }
            Node::Plane { normal, offset } => {
                let call = format!(
                    "sd_plane({p}, {}, {})",
                    self.v3(normal.normalize()),
                    self.s(*offset)
                );
                self.leaf(i, mat, call, "sdf_plane.glsl")
            }
            Node::Torus { major, minor } => {
                let call = format!("sd_torus({p}, {}, {})", self.s(*major), self.s(*minor));
                self.leaf(i, mat, call, "sdf_torus.glsl")
            }
            Node::Cylinder {
                radius,
                half_height,
            } => {
                let call = format!(
                    "sd_cylinder({p}, {}, {})",
                    self.s(*radius),
                    self.s(*half_height)
                );
                self.leaf(i, mat, call, "sdf_cylinder.glsl")
            }
            Node::Capsule {
                radius,
                half_height,
            } => {
                let call = format!(
                    "sd_capsule({p}, {}, {})",
                    self.s(*radius),
                    self.s(*half_height)
                );
                self.leaf(i, mat, call, "sdf_capsule.glsl")
            }
            Node::Union(c) => self.fold(i, c, p, Fold::Min),
            Node::Intersection(c) => self.fold(i, c, p, Fold::Max),
            Node::SmoothUnion { k, children } => {
                self.includes.insert("op_smooth_min.glsl");
                self.fold(i, children, p, Fold::SmoothMin(*k))
            }
            Node::SmoothIntersection { k, children } => {
                self.includes.insert("op_smooth_max.glsl");
                self.fold(i, children, p, Fold::SmoothMax(*k))
            }
            Node::Subtract { base, cut } => {
                let (da, ma) = self.node(base, p);
                let (db, _) = self.node(cut, p);
                self.line(format!("PRECISE real d{i} = max({da}, -{db});"));
                (format!("d{i}"), ma)
            }
            Node::SmoothSubtract { k, base, cut } => {
                self.includes.insert("op_smooth_max.glsl");
                let (da, ma) = self.node(base, p);
                let (db, _) = self.node(cut, p);
                let k = self.s(*k);
                self.line(format!("PRECISE real d{i};"));
                self.line("{");
                self.line(format!(
                    "    PRECISE real h = smooth_max_h({da}, -{db}, {k});"
                ));
                self.line(format!("    d{i} = smooth_max_d({da}, -{db}, {k}, h);"));
                self.line("}");
                (format!("d{i}"), ma)
            }
            Node::Translate { offset, child } => {
                self.line(format!("PRECISE real3 p{i} = {p} - {};", self.v3(*offset)));
                self.node(child, &format!("p{i}"))
            }
            Node::Rotate {
                axis,
                degrees,
                child,
            } => {
                let rows = inverse_rotation_rows(*axis, *degrees);
                let r: Vec<String> = rows.iter().map(|r| self.v3(*r)).collect();
                self.line(format!(
                    "PRECISE real3 p{i} = real3(dot3({}, {p}), dot3({}, {p}), dot3({}, {p}));",
                    r[0], r[1], r[2]
                ));
                self.node(child, &format!("p{i}"))
            }
            Node::Scale { factor, child } => {
                self.line(format!(
                    "PRECISE real3 p{i} = {p} * {};",
                    self.s(1.0 / factor)
                ));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                self.line(format!("PRECISE real d{i} = {dc} * {};", self.s(*factor)));
                (format!("d{i}"), mc)
            }
            Node::Twist { axis, rate, child } => {
                self.includes.insert("warp_twist.glsl");
                self.trig = true;
                let (a, b) = axis.plane();
                let ax = axis.index();
                let rate_s = self.s(*rate);
                self.line(format!(
                    "PRECISE real3 p{i} = twist_point({p}, {rate_s}, {ax}, {a}, {b});"
                ));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                match reach {
                    None => (dc, mc),
                    Some(r) => {
                        let radius = self.s(r);
                        let stretch = self.s(shear_norm(rate.abs() * r));
                        self.line(format!(
                            "PRECISE real d{i} = {dc} * twist_far_scale({p}, {a}, {b}, {rate_s}, {radius}, {stretch});"
                        ));
                        (format!("d{i}"), mc)
                    }
                }
            }
            Node::Bend { rate, child } => {
                self.includes.insert("warp_bend.glsl");
                self.trig = true;
                let rate_s = self.s(*rate);
                self.line(format!("PRECISE real3 p{i} = bend_point({p}, {rate_s});"));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                match reach {
                    None => (dc, mc),
                    Some(r) => {
                        let radius = self.s(r);
                        let stretch = self.s(bend_stretch(rate.abs() * r));
                        self.line(format!(
                            "PRECISE real d{i} = {dc} * bend_far_scale({p}, {rate_s}, {radius}, {stretch});"
                        ));
                        (format!("d{i}"), mc)
                    }
                }
            }
            Node::Repeat {
                period,
                count,
                child,
            } => {
                self.line(format!("PRECISE real3 p{i} = {p};"));
                for (ax, name) in AXES.iter().enumerate() {
                    let per = period[ax];
                    // The lowering tests the period in the marcher's precision.
                    if self.lit.conv(per) <= 0.0 {
                        continue;
                    }
                    let inv = if per > 0.0 { 1.0 / per } else { 0.0 };
                    match count {
                        None => {
                            self.includes.insert("warp_repeat.glsl");
                            self.line(format!(
                                "p{i}.{name} = repeat_axis({p}.{name}, {}, {});",
                                self.s(per),
                                self.s(inv)
                            ));
                        }
                        Some(c) => {
                            self.includes.insert("warp_repeat_limited.glsl");
                            let h = f64::from(c[ax] - 1) * 0.5;
                            let h2 = self.lit.conv(h) + self.lit.conv(h);
                            self.line(format!(
                                "p{i}.{name} = repeat_axis_limited({p}.{name}, {}, {}, {}, {});",
                                self.s(per),
                                self.s(inv),
                                self.s(h),
                                self.s(h2)
                            ));
                        }
                    }
                }
                self.node(child, &format!("p{i}"))
            }
            Node::Mirror { axis, child } => {
                let name = AXES[axis.index()];
                self.line(format!("PRECISE real3 p{i} = {p};"));
                self.line(format!("p{i}.{name} = abs(p{i}.{name});"));
                self.node(child, &format!("p{i}"))
            }
            Node::Round { radius, child } => {
                let (dc, mc) = self.node(child, p);
                self.line(format!("PRECISE real d{i} = {dc} - {};", self.s(*radius)));
                (format!("d{i}"), mc)
            }
            Node::Onion { thickness, child } => {
                let (dc, mc) = self.node(child, p);
                self.line(format!(
                    "PRECISE real d{i} = abs({dc}) - {};",
                    self.s(*thickness)
                ));
                (format!("d{i}"), mc)
            }
            Node::Displace {
                amplitude,
                frequency,
                child,
            } => {
                self.includes.insert("op_displace.glsl");
                self.trig = true;
                let (dc, mc) = self.node(child, p);
                self.line(format!(
                    "PRECISE real d{i} = {dc} + {} * noise3({p}, {});",
                    self.s(*amplitude),
                    self.s(*frequency)
                ));
                (format!("d{i}"), mc)
            }
            // Materials are resolved to ids on the leaves; the node evaluates its child.
            Node::Material { child, .. } => self.node(child, p),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Fold {
    Min,
    Max,
    SmoothMin(f64),
    SmoothMax(f64),
}
