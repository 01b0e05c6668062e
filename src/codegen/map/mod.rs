//! The scene's distance function as GLSL: `Sample map(real3 p)`, straight-line code written out
//! from the lowered tree of [`crate::plan::lower`] (the one the CPU reference evaluates), each
//! node's variables named by its pre-order index in the scene, each parameter baked in as a
//! literal of the kernel's precision, each node following its formula in `src/cpu/sdf.rs`.
//! Material ids are tracked per node (`mid_N` variables) only when asked to; otherwise the single
//! material is a constant of the result.
//!
//! Culled unions follow their plan exactly as `src/cpu/sdf.rs` evaluates `Op::CulledUnion`:
//! children in the planned order behind their bounds (`shaders/lib/cull.glsl`), groups of
//! primitives in the scene data (read-only storage buffers declared before `map`) walked through
//! their BVH with the same skip pointers.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use glam::DVec3;

mod ao;
mod group;
mod limits;
mod march;
mod prim;
mod repeat;

use super::literal::Lit;
use crate::plan::BIG;
use crate::plan::cull::{self, LowerBound};
use crate::plan::lower::Lowering;
use crate::plan::march::{MarchPlan, Rest};
use crate::plan::tree::{Bound, CulledUnion, LNode, Op, UnionPart};
use crate::precision::Precision;
use crate::precision::vec3::V3;
use crate::scene::{Analysis, Node, PrimKind};
pub use ao::{AO_WALK_MAX_ITEMS, AO_WALK_MAX_SAMPLES, AoGrid, AoGroup, ao_group_code};
pub use limits::DataLimits;
use limits::code_too_large;

/// The generated distance function and what it needs.
#[derive(Debug, Clone)]
pub struct MapCode {
    /// The GLSL of `map`.
    pub code: String,
    /// Library files the code calls into (besides the primitives' files).
    pub includes: BTreeSet<&'static str>,
    /// The primitives the code calls (`shaders/lib/sdf_NAME.glsl` each), in [`PrimKind`] order.
    pub prims: BTreeSet<PrimKind>,
    /// True when sin/cos are used (twist, bend, displace).
    pub trig: bool,
    /// Material ids of the leaves, in the order first met.
    pub leaf_materials: Vec<u32>,
    /// The lower bounds of every node, when culling ([`cull::lower_bounds`]).
    pub bounds: Option<Vec<Option<LowerBound>>>,
    /// Where the exact spheres' BVH of the march plan lies: (nodes, spheres), each (chunk, first
    /// element) (`march_primary` walks it).
    pub spheres_at: Option<(DataAt, DataAt)>,
    /// Where the run-time parameters given to [`generate_map`] lie: (chunk, first element);
    /// `None` when none were given or they found no room.
    pub params_at: Option<(usize, usize)>,
    /// The scene data the code reads, one read-only storage buffer per chunk (`sd0`, `sd1`, … at bindings
    /// [`crate::abi::SCENE_DATA_FIRST_BINDING`]…), 4 values per element, in f64.
    pub data: Vec<Vec<f64>>,
    /// Why the scene does not fit the kernel (a group too large to be evaluated member by
    /// member found no room in the scene data), when it does not.
    pub too_large: Option<String>,
    /// Where the whole field is one group in the scene data: what ambient occlusion's shared
    /// walk needs ([`ao_group_code`]).
    pub ao_group: Option<AoGroup>,
}

struct Gen<'a> {
    analysis: &'a Analysis,
    lit: Lit,
    track: bool,
    body: String,
    /// Scene data of culled unions' groups, in chunks (values, converted to the precision by
    /// the kernel).
    data: Vec<Vec<f64>>,
    includes: BTreeSet<&'static str>,
    prims: BTreeSet<PrimKind>,
    trig: bool,
    leaf_materials: Vec<u32>,
    /// The first group that found no room ([`MapCode::too_large`]).
    too_large: Option<String>,
    /// The node index of the root when it is a culled union of one group, nothing else.
    ao_root: Option<usize>,
    /// The last group placed in the scene data, as ambient occlusion would walk it (without
    /// the union's margins).
    placed_group: Option<AoGroup>,
    /// [`MapCode::ao_group`].
    ao_group: Option<AoGroup>,
    /// The scene data's limits: bytes of a chunk, chunks.
    limits: DataLimits,
    /// The twists whose angles need no range reduction ([`crate::plan::trig::near_twists`]).
    near_twists: &'a BTreeSet<usize>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The name of `map`'s parameter, the point the root is evaluated at.
const MAP_POINT: &str = "p";

/// Where data lies in the scene data: (chunk, first element).
pub type DataAt = (usize, usize);

/// `map_march`, the march's distance of a plan whose rest is a tree of top unions (`tree`, the
/// scene lowered with them).
fn march_map(g: &mut Gen, tree: &LNode<f64>) -> String {
    let map_body = std::mem::take(&mut g.body);
    let (d, m) = g.node(tree, MAP_POINT);
    let mat = if g.track {
        m
    } else {
        format!("{}u", g.leaf_materials.first().copied().unwrap_or(0))
    };
    let body = std::mem::replace(&mut g.body, map_body);
    let mut code = String::new();
    code.push_str(
        "\n// The march's distance (src/plan/march.rs): exact children left out, each top child\n// divided by its own Lipschitz bound, costly ones behind their bounds.\n",
    );
    let _ = writeln!(code, "Sample map_march(real3 {MAP_POINT}) {{");
    code.push_str(&body);
    let _ = writeln!(code, "    return Sample({d}, {mat});");
    code.push_str("}\n");
    code
}

/// Generates `map` for a scene tree; `track` keeps per-node material ids; `culling` plans
/// unions (the tree is lowered as the CPU reference lowers it for the same setting); `params` (4 values an
/// element, possibly none) are placed in the scene data after the map's own; with `march` (a
/// scene-aware plan whose rest is a tree), `map_march` follows `map`; the twists of its second
/// part (pre-order indices) call sin/cos without the range reduction.
pub fn generate_map(
    root: &Node,
    analysis: &Analysis,
    lit: Lit,
    track: bool,
    culling: bool,
    params: &[f64],
    march: (Option<&MarchPlan>, &BTreeSet<usize>),
) -> MapCode {
    generate_map_within(
        (root, analysis),
        (lit, track, culling),
        params,
        march,
        DataLimits::VULKAN,
    )
}

/// [`generate_map`] with the scene data within `limits`.
pub fn generate_map_within(
    (root, analysis): (&Node, &Analysis),
    (lit, track, culling): (Lit, bool, bool),
    params: &[f64],
    (march, near_twists): (Option<&MarchPlan>, &BTreeSet<usize>),
    limits: DataLimits,
) -> MapCode {
    let bounds = culling.then(|| cull::lower_bounds(root, analysis));
    let lowering = Lowering {
        analysis,
        bounds: bounds.as_deref(),
        top: None,
        far_fields: true,
        precision: lit.0,
    };
    let mut g = Gen {
        analysis,
        lit,
        track,
        body: String::new(),
        data: Vec::new(),
        includes: BTreeSet::new(),
        prims: BTreeSet::new(),
        trig: false,
        leaf_materials: Vec::new(),
        too_large: None,
        ao_root: None,
        placed_group: None,
        ao_group: None,
        limits,
        near_twists,
    };
    // The materials in the order the plain code meets them (planned unions do not reorder the
    // material switch).
    g.register_leaves(root, &mut 0);
    // Node i's variables are dN, pN, mN, …: the parameter is `p`, which no node takes (it was
    // `p0` once, the point of a transform at the root, so such a scene did not compile).
    let lowered = lowering.lower(root);
    if let Op::CulledUnion(u) = &lowered.op
        && let [UnionPart::Group(_)] = u.parts.as_slice()
    {
        g.ao_root = Some(lowered.at as usize);
    }
    let (d, m) = g.node(&lowered, MAP_POINT);
    drop(lowered);
    let map_body = std::mem::take(&mut g.body);
    let march_code = march.and_then(|plan| match &plan.rest {
        Rest::Unions(unions) => {
            let tree = Lowering {
                top: Some(unions),
                ..lowering
            }
            .lower(root);
            Some(march_map(&mut g, &tree))
        }
        _ => None,
    });
    let spheres_at = march.and_then(|p| p.spheres.as_ref()).and_then(|s| {
        let at = g.sphere_data(s);
        if at.is_none() && g.too_large.is_none() {
            g.too_large = Some(format!(
                "the BVH of its {} exactly intersected spheres does not fit in the scene data",
                s.balls.len()
            ));
        }
        at
    });
    // Run-time parameters (the all-features kernel's shading data) after the map's own data.
    let params_at = if params.is_empty() {
        None
    } else {
        g.alloc(params.len() / 4)
            .inspect(|at| g.data[at.0].extend_from_slice(params))
    };
    let mat = if track {
        m
    } else {
        format!("{}u", g.leaf_materials.first().copied().unwrap_or(0))
    };
    let mut code = String::new();
    if !g.data.is_empty() {
        let v4 = g.lit.v4();
        code.push_str("// BVH nodes and primitives of culled unions' groups (src/cpu/cull.rs).\n");
        for (c, chunk) in g.data.iter().enumerate() {
            let _ = writeln!(
                code,
                "layout(std430, set = 0, binding = {}) readonly buffer SceneData{c} {{ {v4} sd{c}[]; }}; // {} elements",
                crate::abi::SCENE_DATA_FIRST_BINDING + c as u32,
                chunk.len() / 4
            );
        }
        code.push('\n');
    }
    code.push_str("// The scene's distance and nearest material (src/cpu/sdf.rs eval).\n");
    let _ = writeln!(code, "Sample map(real3 {MAP_POINT}) {{");
    code.push_str(&map_body);
    let _ = writeln!(code, "    return Sample({d}, {mat});");
    code.push_str("}\n");
    if let Some(march) = march_code {
        code.push_str(&march);
    }
    if g.too_large.is_none() && code.len() > g.limits.code_bytes {
        g.too_large = Some(code_too_large(code.len(), g.limits.code_bytes));
    }
    MapCode {
        code,
        spheres_at,
        params_at,
        includes: g.includes,
        prims: g.prims,
        trig: g.trig,
        leaf_materials: g.leaf_materials,
        data: g.data,
        bounds,
        too_large: g.too_large,
        ao_group: g.ao_group,
    }
}

/// Most characters of a node's path in its comment (the end of a longer one, after `...`).
const PATH_COMMENT_CHARS: usize = 120;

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

    /// The literal of a lowered vector.
    fn v(&self, v: V3<f64>) -> String {
        self.lit.v3(v.f64())
    }

    /// The culling test of a bound at `p`: true where the bound (its box, or its radial bound
    /// for a twist or bend) is farther than `thr` (`cull_box` / `cull_radial` in the library).
    fn cull_test(&self, b: &Bound<f64>, p: &str, thr: &str) -> String {
        let lo = self.v(b.lo);
        let hi = self.v(b.hi);
        match &b.radial {
            None => format!("cull_box({p}, {lo}, {hi}, {thr})"),
            Some(r) => format!(
                "cull_radial({p}, {lo}, {hi}, {}, {}, {}, {}, {}, {thr})",
                self.v(r.centre),
                r.plane.0,
                r.plane.1,
                self.s(r.rate),
                self.s(r.stretch)
            ),
        }
    }

    /// A fold over children (union, intersection, smooth union, smooth intersection).
    fn fold(&mut self, i: usize, children: &[LNode<f64>], p: &str, op: Fold) -> (String, String) {
        let Some((first, rest)) = children.split_first() else {
            // Validation rejects empty lists; stay compilable with an empty (far) result.
            self.line(format!("PRECISE real d{i} = {};", self.s(crate::plan::BIG)));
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

    /// Registers the leaf materials of a subtree in pre-order (the order the plain code meets
    /// them).
    fn register_leaves(&mut self, n: &Node, index: &mut usize) {
        let me = *index;
        *index += 1;
        let kids = n.children();
        if kids.is_empty() {
            let mat = self.analysis.nodes[me].material;
            if !self.leaf_materials.contains(&mat) {
                self.leaf_materials.push(mat);
            }
        }
        for (_, c) in kids {
            self.register_leaves(c, index);
        }
    }

    /// The start of a culled union `i` (and of the march's top union): `cull.glsl`, the best
    /// distance so far `d{i}` (and, when materials are tracked, its material `mid_{i}` starting
    /// at `first_mat` and child `idx_{i}`), the margin `m{i}` at `p` for the union's `scale` and
    /// the threshold `t{i}`; returns the margin's relative term as a literal.
    fn culled_start(&mut self, i: usize, first_mat: u32, scale: f64, p: &str) -> String {
        self.includes.insert("cull.glsl");
        let rel = self.s(cull::margin_rel(self.lit.0 == Precision::F64));
        self.line(format!("PRECISE real d{i} = {};", self.s(BIG)));
        if self.track {
            self.line(format!("uint mid_{i} = {first_mat}u;"));
            self.line(format!("uint idx_{i} = 0xffffffffu;"));
        }
        let scale = self.s(scale);
        self.line(format!(
            "PRECISE real m{i} = cull_margin({p}, {scale}, {rel});"
        ));
        self.line(format!(
            "PRECISE real t{i} = cull_threshold(d{i}, m{i}, {rel});"
        ));
        rel
    }

    /// A union evaluated with its culling plan (`culled_union` in src/cpu/sdf.rs).
    fn culled_union(&mut self, i: usize, u: &CulledUnion<f64>, p: &str) -> (String, String) {
        let first_mat = u.first_mat;
        let rel = self.culled_start(i, first_mat, u.scale, p);
        let track = self.track;
        let take = |d: &str, m: &str, child: &str| {
            if track {
                format!(
                    "if ({d} < d{i} || ({d} == d{i} && {child} < idx_{i})) {{ d{i} = {d}; mid_{i} = {m}; idx_{i} = {child}; t{i} = cull_threshold(d{i}, m{i}, {rel}); }}"
                )
            } else {
                format!(
                    "if ({d} < d{i}) {{ d{i} = {d}; t{i} = cull_threshold(d{i}, m{i}, {rel}); }}"
                )
            }
        };
        for part in &u.parts {
            match part {
                UnionPart::Child { child, guard, node } => {
                    match guard {
                        None => self.line("{"),
                        Some(b) => {
                            let test = self.cull_test(b, p, &format!("t{i}"));
                            self.line(format!("CULL_WHERE(!{test}) {{"));
                        }
                    }
                    let (dc, mc) = self.node(node, p);
                    let t = take(&dc, &mc, &format!("{child}u"));
                    self.line(format!("    {t}"));
                    self.line("}");
                }
                UnionPart::Group(group) => self.group(i, group, p, &take),
            }
        }
        if self.ao_root == Some(i) {
            self.ao_group = self.placed_group.take().map(|g| AoGroup {
                scale: self.s(u.scale),
                rel: rel.clone(),
                big: self.s(BIG),
                ..g
            });
        }
        let m = if track {
            format!("mid_{i}")
        } else {
            format!("{first_mat}u")
        };
        (format!("d{i}"), m)
    }

    /// The length of every chunk of the scene data, to go back to with
    /// [`Gen::data_rollback`].
    fn data_mark(&self) -> Vec<usize> {
        self.data.iter().map(Vec::len).collect()
    }

    /// Drops what was added to the scene data since `mark` ([`Gen::data_mark`]).
    fn data_rollback(&mut self, mark: &[usize]) {
        self.data.truncate(mark.len());
        for (chunk, &len) in self.data.iter_mut().zip(mark) {
            chunk.truncate(len);
        }
    }

    /// Bytes of one element of the scene data (a `vec4` or a `dvec4`).
    fn elem_bytes(&self) -> usize {
        match self.lit.0 {
            Precision::F32 => 16,
            Precision::F64 => 32,
        }
    }

    /// Room for `len` elements in a chunk of the scene data: (chunk, first element), or `None`
    /// when every chunk is full.
    fn alloc(&mut self, len: usize) -> Option<(usize, usize)> {
        let bytes = self.elem_bytes();
        let cap = self.limits.chunk_bytes / bytes;
        if len > cap {
            return None;
        }
        if let Some(c) = self.data.iter().position(|c| c.len() / 4 + len <= cap) {
            return Some((c, self.data[c].len() / 4));
        }
        if self.data.len() < self.limits.chunks {
            self.data.push(Vec::new());
            return Some((self.data.len() - 1, 0));
        }
        None
    }

    /// Emits node `n` evaluated at the point variable `p`; returns (distance variable, material
    /// expression).
    fn node(&mut self, n: &LNode<f64>, p: &str) -> (String, String) {
        let i = n.at as usize;
        let path = &self.analysis.nodes[i].path;
        // The end of a deep node's path: the whole of it on every node of a chain is the square
        // of its depth in comments, counted in the code's bound (199 levels of `Subtract` were
        // 857 KiB of comments for 11 KiB of code, and refused).
        let shown = match path.len().checked_sub(PATH_COMMENT_CHARS) {
            // Paths are ASCII (node kinds, fields and indices).
            Some(cut) if cut > 0 && path.is_char_boundary(cut) => format!("...{}", &path[cut..]),
            _ => path.clone(),
        };
        self.line(format!("// {shown}"));
        match &n.op {
            Op::Prim { prim, mat } => self.primitive(i, prim, *mat, p),
            Op::Union(_)
            | Op::CulledUnion(_)
            | Op::MarchUnion(_)
            | Op::Intersection(_)
            | Op::SmoothUnion { .. }
            | Op::SmoothIntersection { .. }
            | Op::Subtract { .. }
            | Op::SmoothSubtract { .. } => self.operator(i, &n.op, p),
            Op::Translate { .. } | Op::Rotate { .. } | Op::Scale { .. } => {
                self.transform(i, &n.op, p)
            }
            Op::Twist { .. } | Op::Bend { .. } => self.twist_or_bend(i, &n.op, p),
            Op::Repeat {
                period,
                half,
                near,
                child,
                ..
            } => self.repeat(i, period.f64(), half.map(V3::f64), near.as_ref(), child, p),
            _ => self.unary(i, &n.op, p),
        }
    }

    /// A mirror or an operator on its child's distance (rounding, onion, displacement).
    fn unary(&mut self, i: usize, op: &Op<f64>, p: &str) -> (String, String) {
        match op {
            Op::Mirror { axis, child } => {
                let name = AXES[*axis];
                self.line(format!("PRECISE real3 p{i} = {p};"));
                self.line(format!("p{i}.{name} = abs(p{i}.{name});"));
                self.node(child, &format!("p{i}"))
            }
            Op::Round { r, child } => {
                let (dc, mc) = self.node(child, p);
                self.line(format!("PRECISE real d{i} = {dc} - {};", self.s(*r)));
                (format!("d{i}"), mc)
            }
            Op::Onion { t, child } => {
                let (dc, mc) = self.node(child, p);
                self.line(format!("PRECISE real d{i} = abs({dc}) - {};", self.s(*t)));
                (format!("d{i}"), mc)
            }
            Op::Displace { amp, freq, child } => {
                self.includes.insert("op_displace.glsl");
                self.trig = true;
                let (dc, mc) = self.node(child, p);
                self.line(format!(
                    "PRECISE real d{i} = {dc} + {} * noise3({p}, {});",
                    self.s(*amp),
                    self.s(*freq)
                ));
                (format!("d{i}"), mc)
            }
            other => unreachable!("not a unary node: {other:?}"),
        }
    }

    /// A boolean or smooth operator.
    fn operator(&mut self, i: usize, op: &Op<f64>, p: &str) -> (String, String) {
        match op {
            Op::MarchUnion(u) => self.march_union(i, u, p),
            Op::CulledUnion(u) => self.culled_union(i, u, p),
            Op::Union(c) => self.fold(i, c, p, Fold::Min),
            Op::Intersection(c) => self.fold(i, c, p, Fold::Max),
            Op::SmoothUnion { k, children } => {
                self.includes.insert("op_smooth_min.glsl");
                self.fold(i, children, p, Fold::SmoothMin(*k))
            }
            Op::SmoothIntersection { k, children } => {
                self.includes.insert("op_smooth_max.glsl");
                self.fold(i, children, p, Fold::SmoothMax(*k))
            }
            Op::Subtract(base, cut) => {
                let (da, ma) = self.node(base, p);
                let (db, _) = self.node(cut, p);
                self.line(format!("PRECISE real d{i} = max({da}, -{db});"));
                (format!("d{i}"), ma)
            }
            Op::SmoothSubtract { k, base, cut } => {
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
            other => unreachable!("not an operator node: {other:?}"),
        }
    }

    /// A translation, rotation or uniform scale.
    fn transform(&mut self, i: usize, op: &Op<f64>, p: &str) -> (String, String) {
        match op {
            Op::Translate { offset, child } => {
                self.line(format!("PRECISE real3 p{i} = {p} - {};", self.v(*offset)));
                self.node(child, &format!("p{i}"))
            }
            Op::Rotate { rows, child } => {
                let r: Vec<String> = rows.iter().map(|r| self.v(*r)).collect();
                self.line(format!(
                    "PRECISE real3 p{i} = real3(dot3({}, {p}), dot3({}, {p}), dot3({}, {p}));",
                    r[0], r[1], r[2]
                ));
                self.node(child, &format!("p{i}"))
            }
            Op::Scale { s, inv, child } => {
                self.line(format!("PRECISE real3 p{i} = {p} * {};", self.s(*inv)));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                self.line(format!("PRECISE real d{i} = {dc} * {};", self.s(*s)));
                (format!("d{i}"), mc)
            }
            other => unreachable!("not a transform node: {other:?}"),
        }
    }

    /// A twist or a bend, rescaled beyond its reach.
    fn twist_or_bend(&mut self, i: usize, op: &Op<f64>, p: &str) -> (String, String) {
        self.includes.insert("warp_far.glsl");
        self.trig = true;
        match op {
            Op::Twist {
                axis,
                plane: (a, b),
                rate,
                reach,
                child,
            } => {
                self.includes.insert("warp_twist.glsl");
                let rate_s = self.s(*rate);
                // An angle the plan bounds within ±3 skips the reduction (the identity there).
                let near = self.near_twists.contains(&i);
                let f = if near {
                    "twist_point_near"
                } else {
                    "twist_point"
                };
                self.line(format!(
                    "PRECISE real3 p{i} = {f}({p}, {rate_s}, {axis}, {a}, {b});"
                ));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                let Some(r) = reach else { return (dc, mc) };
                let (radius, stretch) = (self.s(r.radius), self.s(r.stretch));
                let (lo, hi) = (self.v(r.lo), self.v(r.hi));
                self.line(format!(
                    "PRECISE real d{i} = twist_far_field({dc}, {p}, {a}, {b}, {rate_s}, {radius}, {stretch}, {lo}, {hi});"
                ));
                (format!("d{i}"), mc)
            }
            Op::Bend { rate, reach, child } => {
                self.includes.insert("warp_bend.glsl");
                let rate_s = self.s(*rate);
                self.line(format!("PRECISE real3 p{i} = bend_point({p}, {rate_s});"));
                let (dc, mc) = self.node(child, &format!("p{i}"));
                let Some(r) = reach else { return (dc, mc) };
                let (radius, stretch) = (self.s(r.radius), self.s(r.stretch));
                let (lo, hi) = (self.v(r.lo), self.v(r.hi));
                self.line(format!(
                    "PRECISE real d{i} = bend_far_field({dc}, {p}, {rate_s}, {radius}, {stretch}, {lo}, {hi});"
                ));
                (format!("d{i}"), mc)
            }
            other => unreachable!("not a twist or bend node: {other:?}"),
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

#[cfg(test)]
mod tests;
