//! The scene's distance function as GLSL: `Sample map(real3 p)`, straight-line code generated
//! from the tree in the pre-order of [`crate::scene::Analysis::nodes`], each parameter baked in
//! as a literal converted as [`crate::cpu::program::Program`] converts it, each node following
//! its formula in `src/cpu/sdf.rs`. Material ids are tracked per node (`mid_N` variables) only
//! when asked to; otherwise the single material is a constant of the result.
//!
//! With culling, unions follow their [`crate::cpu::cull::UnionPlan`] exactly as
//! `src/cpu/sdf.rs` evaluates `CNode::CulledUnion`: children in the planned order behind their
//! bounds (`shaders/cull.glsl`), groups of primitives as constant arrays (declared before `map`)
//! walked through their BVH with the same skip pointers.

use std::collections::BTreeSet;
use std::fmt::Write as _;

use glam::DVec3;

use super::literal::Lit;
use crate::Precision;
use crate::cpu::cull::{self, GroupPlan, LowerBound, Part, PrimKind, UnionPlan};
use crate::cpu::program::{BIG, inverse_rotation_rows};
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
    /// The lower bounds of every node, when culling ([`cull::lower_bounds`]).
    pub bounds: Option<Vec<Option<LowerBound>>>,
    /// Where the run-time parameters given to [`generate_map`] lie: (chunk, first element);
    /// `None` when none were given or they found no room.
    pub params_at: Option<(usize, usize)>,
    /// The scene data the code reads, one read-only storage buffer per chunk (`sd0`, `sd1`, … at bindings
    /// [`crate::abi::SCENE_DATA_FIRST_BINDING`]…), 4 values per element, in f64.
    pub data: Vec<Vec<f64>>,
}

struct Gen<'a> {
    analysis: &'a Analysis,
    lit: Lit,
    track: bool,
    body: String,
    /// Scene data of culled unions' groups, in chunks (values, converted to the precision by
    /// the kernel).
    data: Vec<Vec<f64>>,
    index: usize,
    includes: BTreeSet<&'static str>,
    trig: bool,
    leaf_materials: Vec<u32>,
    /// Lower bounds of every node when culling.
    bounds: Option<Vec<Option<LowerBound>>>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

/// The name of `map`'s parameter, the point the root is evaluated at.
const MAP_POINT: &str = "p";

/// Where data lies in the scene data: (chunk, first element).
type DataAt = (usize, usize);

/// Generates `map` for a scene tree; `track` keeps per-node material ids; `culling` plans
/// unions as [`crate::cpu::program::Program`] does for the same setting; `params` (4 values an
/// element, possibly none) are placed in the scene data after the map's own.
pub fn generate_map(
    root: &Node,
    analysis: &Analysis,
    lit: Lit,
    track: bool,
    culling: bool,
    params: &[f64],
) -> MapCode {
    let mut g = Gen {
        analysis,
        lit,
        track,
        body: String::new(),
        data: Vec::new(),
        index: 0,
        includes: BTreeSet::new(),
        trig: false,
        leaf_materials: Vec::new(),
        bounds: culling.then(|| cull::lower_bounds(root, analysis)),
    };
    // Node i's variables are dN, pN, mN, …: the parameter is `p`, which no node takes (it was
    // `p0` once, the point of a transform at the root, so such a scene did not compile).
    let (d, m) = g.node(root, MAP_POINT);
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
        let v4 = g.v4_type();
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
    code.push_str(&g.body);
    let _ = writeln!(code, "    return Sample({d}, {mat});");
    code.push_str("}\n");
    MapCode {
        code,
        params_at,
        includes: g.includes,
        trig: g.trig,
        leaf_materials: g.leaf_materials,
        data: g.data,
        bounds: g.bounds,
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

    /// Registers the leaf materials of a subtree in pre-order (the order the plain code meets
    /// them), so planning a union does not reorder the material switch.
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

    /// The vec4 type of the precision.
    fn v4_type(&self) -> &'static str {
        match self.lit.0 {
            Precision::F32 => "vec4",
            Precision::F64 => "dvec4",
        }
    }

    /// A union evaluated with its culling plan (`culled_union` in src/cpu/sdf.rs).
    fn culled_union(
        &mut self,
        i: usize,
        n: &Node,
        children: &[Node],
        plan: &UnionPlan,
        p: &str,
    ) -> (String, String) {
        self.includes.insert("cull.glsl");
        let mut at = i;
        self.register_leaves(n, &mut at);
        let end = at;
        let rel = self.s(cull::margin_rel(self.lit.0 == Precision::F64));
        let first_mat = self.analysis.nodes[cull::first_leaf(n, i)].material;
        let track = self.track;
        self.line(format!("PRECISE real d{i} = {};", self.s(BIG)));
        if track {
            self.line(format!("uint mid_{i} = {first_mat}u;"));
            self.line(format!("uint idx_{i} = 0xffffffffu;"));
        }
        self.line(format!(
            "PRECISE real m{i} = cull_margin({p}, {}, {rel});",
            self.s(plan.scale)
        ));
        self.line(format!(
            "PRECISE real t{i} = cull_threshold(d{i}, m{i}, {rel});"
        ));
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
        for part in &plan.parts {
            match part {
                Part::Child { child, node, guard } => {
                    match guard {
                        None => self.line("{"),
                        Some(b) => {
                            let lo = self.v3(cull::capped(b.aabb.min));
                            let hi = self.v3(cull::capped(b.aabb.max));
                            let test = match &b.radial {
                                None => format!("cull_box({p}, {lo}, {hi}, t{i})"),
                                Some(r) => format!(
                                    "cull_radial({p}, {lo}, {hi}, {}, {}, {}, {}, {}, t{i})",
                                    self.v3(r.centre),
                                    r.plane.0,
                                    r.plane.1,
                                    self.s(r.rate),
                                    self.s(r.stretch)
                                ),
                            };
                            self.line(format!("CULL_WHERE(!{test}) {{"));
                        }
                    }
                    self.index = *node;
                    let (dc, mc) = self.node(&children[*child], p);
                    let t = take(&dc, &mc, &format!("{child}u"));
                    self.line(format!("    {t}"));
                    self.line("}");
                }
                Part::Group(group) => self.group(i, children, group, p, &take),
            }
        }
        self.index = end;
        let m = if track {
            format!("mid_{i}")
        } else {
            format!("{first_mat}u")
        };
        (format!("d{i}"), m)
    }

    /// The GLSL distance call of a group primitive of `kind` at `q{tag}` from its data `a{tag}`
    /// (offset, p0) and `b{tag}` (parameters), with the library file it needs.
    fn prim_call(kind: PrimKind, tag: &str) -> (&'static str, String) {
        match kind {
            PrimKind::Sphere => ("sdf_sphere.glsl", format!("sd_sphere(q{tag}, a{tag}.w)")),
            PrimKind::Cuboid => (
                "sdf_box.glsl",
                format!("sd_box(q{tag}, b{tag}.xyz, a{tag}.w)"),
            ),
            PrimKind::Torus => (
                "sdf_torus.glsl",
                format!("sd_torus(q{tag}, a{tag}.w, b{tag}.x)"),
            ),
            PrimKind::Cylinder => (
                "sdf_cylinder.glsl",
                format!("sd_cylinder(q{tag}, a{tag}.w, b{tag}.x)"),
            ),
            PrimKind::Capsule => (
                "sdf_capsule.glsl",
                format!("sd_capsule(q{tag}, a{tag}.w, b{tag}.x)"),
            ),
        }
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

    /// Room for `len` elements in a chunk of the scene data: (chunk, first element), or `None`
    /// when every chunk is full.
    fn alloc(&mut self, len: usize) -> Option<(usize, usize)> {
        let bytes = match self.lit.0 {
            Precision::F32 => 16,
            Precision::F64 => 32,
        };
        let cap = crate::abi::SCENE_DATA_CHUNK_BYTES as usize / bytes;
        if len > cap {
            return None;
        }
        if let Some(c) = self.data.iter().position(|c| c.len() / 4 + len <= cap) {
            return Some((c, self.data[c].len() / 4));
        }
        if self.data.len() < crate::abi::SCENE_DATA_MAX_CHUNKS as usize {
            self.data.push(Vec::new());
            return Some((self.data.len() - 1, 0));
        }
        None
    }

    /// A group of a culled union: its BVH nodes and primitives in the scene data, and the walk
    /// over them (`culled_union` in src/cpu/sdf.rs). Without room in the scene data, its members
    /// are evaluated one by one (same result).
    fn group(
        &mut self,
        i: usize,
        children: &[Node],
        group: &GroupPlan,
        p: &str,
        take: &dyn Fn(&str, &str, &str) -> String,
    ) {
        let v4 = self.v4_type();
        let nn = group.nodes.len();
        let ni = group.items.len();
        let (file, call) = Self::prim_call(group.kind, &i.to_string());
        let uses_b = group.kind != PrimKind::Sphere;
        let stride = 1 + usize::from(uses_b) + usize::from(self.track);
        // Nodes: (lo, skip), (hi, 8 · start + count); items: (offset, p0)[, params][, (mat, child)].
        let mut nodes = Vec::with_capacity(nn * 8);
        for n in &group.nodes {
            let lo = cull::capped(n.aabb.min);
            let hi = cull::capped(n.aabb.max);
            let count = n.end - n.start;
            nodes.extend([lo.x, lo.y, lo.z, f64::from(n.skip)]);
            nodes.extend([hi.x, hi.y, hi.z, f64::from(8 * n.start + count)]);
        }
        let mut items = Vec::with_capacity(ni * stride * 4);
        for item in &group.items {
            let o = item.single.offset;
            let (p0, rest) = match cull::single_prim(&children[item.child]) {
                Node::Sphere { radius } => (*radius, [0.0; 4]),
                Node::Cuboid { half, rounding } => {
                    let bb = *half - DVec3::splat(*rounding);
                    (*rounding, [bb.x, bb.y, bb.z, 0.0])
                }
                Node::Torus { major, minor } => (*major, [*minor, 0.0, 0.0, 0.0]),
                Node::Cylinder {
                    radius,
                    half_height,
                }
                | Node::Capsule {
                    radius,
                    half_height,
                } => (*radius, [*half_height, 0.0, 0.0, 0.0]),
                other => unreachable!("a group holds primitives, not {}", other.kind()),
            };
            items.extend([o.x, o.y, o.z, p0]);
            if uses_b {
                items.extend(rest);
            }
            if self.track {
                let mat = self.analysis.nodes[item.single.prim].material;
                items.extend([f64::from(mat), item.child as f64, 0.0, 0.0]);
            }
        }
        let saved = self.data_mark();
        let room = self
            .alloc(nn * 2)
            .inspect(|at| self.data[at.0].extend_from_slice(&nodes))
            .and_then(|n_at| {
                self.alloc(ni * stride).map(|at| {
                    self.data[at.0].extend_from_slice(&items);
                    (n_at, at)
                })
            });
        let Some(((nc, nodes_at), (ic, items_at))) = room else {
            // No room: the members one by one, unguarded.
            self.data_rollback(&saved);
            let indices = cull::child_indices(children, i);
            for item in &group.items {
                let child = &children[item.child];
                self.index = indices[item.child];
                let (dc, mc) = self.node(child, p);
                let t = take(&dc, &mc, &format!("{}u", item.child));
                self.line(t);
            }
            return;
        };
        self.includes.insert(file);
        let root = &group.nodes[0].aabb;
        let (rlo, rhi) = (
            self.v3(cull::capped(root.min)),
            self.v3(cull::capped(root.max)),
        );
        // The distance of the item whose data starts at sd{chunk}[k{i}], offered to the minimum.
        let track = self.track;
        let item = |chunk: usize| {
            let mut body = vec![format!("    {v4} a{i} = sd{chunk}[k{i}];")];
            if uses_b {
                body.push(format!("    {v4} b{i} = sd{chunk}[k{i} + 1u];"));
            }
            body.push(format!("    PRECISE real3 q{i} = {p} - a{i}.xyz;"));
            body.push(format!("    PRECISE real e{i} = {call};"));
            let (mat, child) = if track {
                let id = stride - 1;
                body.push(format!("    {v4} id{i} = sd{chunk}[k{i} + {id}u];"));
                (format!("uint(id{i}.x)"), format!("uint(id{i}.y)"))
            } else {
                ("0u".to_string(), "0u".to_string())
            };
            body.push(format!("    {}", take(&format!("e{i}"), &mat, &child)));
            body
        };
        let grid = group.grid.as_ref().and_then(|g| {
            self.grid_data(g, &items, stride)
                .map(|(cells, entries)| (g, cells, entries))
        });
        self.line(format!(
            "CULL_WHERE(!cull_box({p}, {rlo}, {rhi}, t{i})) {{ // {:?} group of {ni}: BVH of {nn} nodes at sd{nc}[{nodes_at}], primitives at sd{ic}[{items_at}]",
            group.kind
        ));
        // The items of the leaf whose second word is w{i}.
        let mut leaf = Vec::new();
        leaf.push(format!(
            "for (uint j{i} = w{i} >> 3; j{i} < (w{i} >> 3) + (w{i} & 7u); j{i}++) {{"
        ));
        leaf.push(format!("    uint k{i} = {items_at}u + {stride}u * j{i};"));
        leaf.extend(item(ic));
        leaf.push("}".to_string());
        let node = |n: &str, half: &str| format!("sd{nc}[{nodes_at}u + 2u * {n}{half}]");
        if let Some((g, (cc, cells_at), (ec, entries_at))) = &grid {
            // The cell lists (sdf.rs culled_union): the list of the cell holding p, or of the
            // grid's cell nearest to it, gives the first threshold; inside the grid and below
            // the reach it is the answer.
            let [nx, ny, nz] = g.dims;
            self.line(format!(
                "    // Cell lists: {nx}×{ny}×{nz} cells of {:e}, {} entries at sd{ec}[{entries_at}], cells at sd{cc}[{cells_at}].",
                g.cell,
                g.entries.len()
            ));
            self.line(format!(
                "    PRECISE real3 gq{i} = ({p} - {}) * {};",
                self.v3(g.origin),
                self.s(1.0 / g.cell)
            ));
            let dims = self.v3(DVec3::new(f64::from(nx), f64::from(ny), f64::from(nz)));
            self.line(format!(
                "    bool gin{i} = all(greaterThanEqual(gq{i}, real3(0.0))) && all(lessThan(gq{i}, {dims}));"
            ));
            // min() keeps the cell in the grid whatever the conversion makes of NaN or huge values.
            self.line(format!(
                "    uvec3 gc{i} = min(uvec3(max(floor(gq{i}), real3(0.0))), uvec3({}u, {}u, {}u));",
                nx - 1,
                ny - 1,
                nz - 1
            ));
            self.line(format!(
                "    uint cell{i} = (gc{i}.z * {ny}u + gc{i}.y) * {nx}u + gc{i}.x;"
            ));
            self.line(format!(
                "    {v4} ch{i} = sd{cc}[{cells_at}u + (cell{i} >> 1)];"
            ));
            self.line(format!("    bool even{i} = (cell{i} & 1u) == 0u;"));
            self.line(format!(
                "    uint gfirst{i} = uint(even{i} ? ch{i}.x : ch{i}.z);"
            ));
            self.line(format!(
                "    uint gend{i} = gfirst{i} + uint(even{i} ? ch{i}.y : ch{i}.w);"
            ));
            self.line(format!(
                "    for (uint j{i} = gfirst{i}; j{i} < gend{i}; j{i}++) {{"
            ));
            self.line(format!(
                "        uint k{i} = {entries_at}u + {stride}u * j{i};"
            ));
            for l in item(*ec) {
                self.line(format!("    {l}"));
            }
            self.line("    }");
            // Rounded down, as Grid::of rounds it for the CPU reference.
            let reach = g.reach * (1.0 - 4.0 * f64::from(f32::EPSILON));
            self.line(format!(
                "    CULL_WHERE(!(gin{i} && t{i} < {})) {{",
                self.s(reach)
            ));
        }
        // Near-first: descend to the leaf nearer to p at every level and take its items first,
        // for a tight threshold (with a grid, only where the cell's list is empty). Each
        // invocation walks on its own: walking per subgroup (a node skipped only when every
        // invocation culls it, subgroupAll) kept the scene data reads uniform but made 4096
        // spheres 1.35× slower on lavapipe; trying first the primitive the invocation found
        // nearest in its previous evaluation (instead of the descent) was 1.45× slower.
        // Iterations matter on llvmpipe beyond their cost: it ends every loop of an invocation
        // once all its loops together ran 65535 iterations (the shared limiter of gallivm,
        // LP_MAX_TGSI_LOOP_ITERATIONS), so a walk must stay short: a depth-first walk from no
        // threshold at all would not.
        let first_word = format!("uint({}.w)", node(&format!("g{i}"), " + 1u"));
        if grid.is_some() {
            self.line(format!("    uint g{i} = 0xffffffffu;"));
            self.line(format!("    uint w{i} = 0u;"));
            self.line(format!("    CULL_WHERE(gend{i} == gfirst{i}) {{"));
            self.line(format!("    g{i} = 0u;"));
            self.line(format!("    w{i} = {first_word};"));
        } else {
            self.line(format!("    uint g{i} = 0u;"));
            self.line(format!("    uint w{i} = {first_word};"));
        }
        self.line(format!("    while ((w{i} & 7u) == 0u) {{"));
        self.line(format!("        uint l{i} = g{i} + 1u;"));
        self.line(format!(
            "        {v4} llo{i} = {};",
            node(&format!("l{i}"), "")
        ));
        self.line(format!(
            "        {v4} lhi{i} = {};",
            node(&format!("l{i}"), " + 1u")
        ));
        self.line(format!("        uint r{i} = uint(llo{i}.w);"));
        self.line(format!(
            "        bool left{i} = cull_box_d2({p}, llo{i}.xyz, lhi{i}.xyz) <= cull_box_d2({p}, {}.xyz, {}.xyz);",
            node(&format!("r{i}"), ""),
            node(&format!("r{i}"), " + 1u")
        ));
        self.line(format!("        g{i} = left{i} ? l{i} : r{i};"));
        self.line(format!(
            "        w{i} = uint({}.w);",
            node(&format!("g{i}"), " + 1u")
        ));
        self.line("    }");
        for l in &leaf {
            self.line(format!("    {l}"));
        }
        if grid.is_some() {
            self.line("    }");
        }
        // Then every node depth-first, skipping the subtrees it culls.
        self.line(format!("    uint n{i} = 0u;"));
        self.line(format!("    while (n{i} < {nn}u) {{"));
        self.line(format!(
            "        if (n{i} == g{i}) {{ n{i} = n{i} + 1u; continue; }}"
        ));
        self.line(format!(
            "        {v4} lo{i} = {};",
            node(&format!("n{i}"), "")
        ));
        self.line(format!(
            "        {v4} hi{i} = {};",
            node(&format!("n{i}"), " + 1u")
        ));
        self.line(format!(
            "        if (cull_box({p}, lo{i}.xyz, hi{i}.xyz, t{i})) {{ n{i} = uint(lo{i}.w); continue; }}"
        ));
        self.line(format!("        w{i} = uint(hi{i}.w);"));
        for l in &leaf {
            self.line(format!("        {l}"));
        }
        self.line(format!(
            "        n{i} = (w{i} & 7u) != 0u ? uint(lo{i}.w) : n{i} + 1u;"
        ));
        self.line("    }");
        if grid.is_some() {
            self.line("    }");
        }
        self.line("}");
    }

    /// The scene data of a group's grid: the cells' (first entry, count) pairs, two cells to an
    /// element, and each entry's copy of its item's data (`stride` elements, from `items`, the
    /// group's item data). Returns where the cells and the entries are, or `None` (no grid: the
    /// BVH alone) when they do not fit.
    fn grid_data(
        &mut self,
        grid: &cull::GroupGrid,
        items: &[f64],
        stride: usize,
    ) -> Option<(DataAt, DataAt)> {
        let width = 4 * stride;
        let mut cells = Vec::with_capacity(grid.cells.len().div_ceil(2) * 4);
        for &(first, count) in &grid.cells {
            cells.extend([f64::from(first), f64::from(count)]);
        }
        cells.resize(grid.cells.len().div_ceil(2) * 4, 0.0);
        let saved = self.data_mark();
        let cells_at = self.alloc(cells.len() / 4)?;
        self.data[cells_at.0].extend_from_slice(&cells);
        let Some(entries_at) = self.alloc(grid.entries.len() * stride) else {
            self.data_rollback(&saved);
            return None;
        };
        let chunk = &mut self.data[entries_at.0];
        chunk.reserve(grid.entries.len() * width);
        for &e in &grid.entries {
            let e = e as usize;
            chunk.extend_from_slice(&items[e * width..(e + 1) * width]);
        }
        Some((cells_at, entries_at))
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
            Node::Union(c) => {
                let plan = self.bounds.as_ref().and_then(|b| cull::plan_union(c, i, b));
                match plan {
                    Some(plan) => self.culled_union(i, n, c, &plan, p),
                    None => self.fold(i, c, p, Fold::Min),
                }
            }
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
