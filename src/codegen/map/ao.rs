//! Ambient occlusion over a scene whose whole field is one group of a culled union (a wall of
//! primitives in the scene data): `ao.glsl`'s sum, its samples' distances found in one walk of
//! the group's BVH instead of one `map` each.
//!
//! Each sample keeps its own minimum, margin and threshold, exactly as `map` keeps them for its
//! point, and a node is culled only where it culls every sample, so each sample's distance is
//! the minimum over a superset of what `map` visits for it: the same value (a minimum of the
//! same items' distances, computed the same way). The CPU reference evaluates the samples one by
//! one (`Shader::ambient_occlusion`); the pictures are bit-identical. Groups of at most
//! [`AO_WALK_MAX_ITEMS`] items (beyond, the samples' nodes overlap too little to gain).
//!
//! Where the group has cell lists, each sample first takes the list of the cell under it (its
//! point clamped into the group's box): every unlisted item is farther than `√(reach² + h²)`,
//! `h` the point's distance from the box (`plan::cull::GroupGrid::reach`), so a threshold below
//! that bound settles the sample, and the walk runs only where some sample is not settled — on
//! llvmpipe only in SIMD vectors with such a lane. The bench's wall of 4096 spheres: 0.079–0.086
//! → 0.039–0.050 s of GPU time (3 pairs), the same picture bit for bit. The lists are taken
//! one sample a pass of a loop ([`AoGrid::lists`]): five copies made the kernel a quarter
//! larger for the same GPU time.

use std::fmt::Write as _;

/// Most samples the walk is written for (it unrolls them); more are evaluated one by one.
pub const AO_WALK_MAX_SAMPLES: u32 = 8;

/// Most items of a group walked once for all samples; larger groups are walked per sample.
/// Measured on lavapipe (walls of spheres at 512×384, AO of 5 samples, GPU time, median of 6–8
/// renders each, shared walk against per-sample): 256 spheres 0.025 against 0.032 s, 4096 0.050
/// against 0.054 s, 16384 0.085 against 0.069 s — the denser the wall, the less the samples'
/// visited nodes overlap, and the shared walk tests every visited node for every sample.
pub const AO_WALK_MAX_ITEMS: usize = 4096;

/// What the walk needs of the group: its data's places and its items' distance.
#[derive(Debug, Clone)]
pub struct AoGroup {
    /// The primitive's call on `q_ao` (and `a_ao`, `b_ao`).
    pub(super) call: String,
    /// Items carry a second element.
    pub(super) uses_b: bool,
    /// Elements per item.
    pub(super) stride: usize,
    /// BVH nodes; chunk and first element of the nodes; of the items.
    pub(super) nn: usize,
    pub(super) nodes: (usize, usize),
    pub(super) items: (usize, usize),
    /// `vec4` or `dvec4`.
    pub(super) v4: &'static str,
    /// The union's margin scale and relative margin, as literals.
    pub(super) scale: String,
    pub(super) rel: String,
    /// The minimum's start value (`plan::BIG`) as a literal.
    pub(super) big: String,
    /// The group's cell lists, when it has them.
    pub(super) grid: Option<AoGrid>,
}

/// What the walk needs of a group's grid (`plan::cull::GroupGrid`): each sample takes the list
/// of the cell under it first, and the walk runs only where some sample's list does not settle
/// its distance.
#[derive(Debug, Clone)]
pub struct AoGrid {
    /// Cell (0, 0, 0)'s corner and 1 / the cell side, as literals.
    pub(super) origin: String,
    pub(super) inv_cell: String,
    /// Cells along x, y and z.
    pub(super) dims: [u32; 3],
    /// Chunk and first element of the cells' (first, count) pairs; of the entries.
    pub(super) cells: (usize, usize),
    pub(super) entries: (usize, usize),
    /// The grid's reach, rounded down, as a literal.
    pub(super) reach: String,
    /// The group's box (its BVH root's), as literals.
    pub(super) root: (String, String),
    /// The dimensions, for the comment.
    pub(super) cells_label: String,
}

impl AoGrid {
    /// The samples' lists, one sample a pass of a loop the compiler cannot unroll (its count
    /// goes through `pc.pad`: five copies made the kernel a quarter larger, SPIR-V lavapipe
    /// translates at every pipeline creation): the cell of the sample's point clamped into the
    /// group's box, each listed item offered to it, then whether the list settles it — every
    /// unlisted item is farther than `√(reach² + h²)`, `h` the point's distance from the box
    /// (`GroupGrid::reach`), taken a little short (a relative 2⁻¹⁰ and the sample's margin)
    /// against rounding.
    fn lists(&self, g: &AoGroup, samples: u32) -> Vec<String> {
        let (cc, cells_at) = self.cells;
        let (ec, entries_at) = self.entries;
        let (ic, items_at) = g.items;
        let [nx, ny, nz] = self.dims;
        let (lo, hi) = &self.root;
        let v4 = g.v4;
        // `s == 0u ? x0 : s == 1u ? x1 : … x{n-1}`.
        let pick = |x: &str| {
            let mut e = format!("{x}{}", samples - 1);
            for s in (0..samples - 1).rev() {
                e = format!("s == {s}u ? {x}{s} : {e}");
            }
            e
        };
        let mut out: Vec<String> = (0..samples)
            .map(|s| format!("bool settled{s} = false;"))
            .collect();
        out.push(format!(
            "for (uint s = 0u; s < {samples}u + pc.pad; s++) {{"
        ));
        let mut body = vec![
            format!("PRECISE real3 qs = {};", pick("q")),
            format!("PRECISE real ms = {};", pick("m")),
            format!("PRECISE real ds = {};", g.big),
            format!("PRECISE real ts = cull_threshold(ds, ms, {});", g.rel),
            format!("PRECISE real3 qc = clamp(qs, {lo}, {hi});"),
            format!(
                "uvec3 gc = min(uvec3(max(floor((qc - {}) * {}), real3(0.0))), uvec3({}u, {}u, {}u));",
                self.origin,
                self.inv_cell,
                nx - 1,
                ny - 1,
                nz - 1
            ),
            format!("uint cell = (gc.z * {ny}u + gc.y) * {nx}u + gc.x;"),
            format!("{v4} ch = sd{cc}[{cells_at}u + (cell >> 1)];"),
            "bool even = (cell & 1u) == 0u;".to_string(),
            "uint gfirst = uint(even ? ch.x : ch.z);".to_string(),
            "for (uint j = gfirst; j < gfirst + uint(even ? ch.y : ch.w); j++) {".to_string(),
            format!(
                "    uint k = {items_at}u + {}u * uint(sd{ec}[{entries_at}u + (j >> 2)][j & 3u]);",
                g.stride
            ),
            format!("    {v4} a_ao = sd{ic}[k];"),
        ];
        if g.uses_b {
            body.push(format!("    {v4} b_ao = sd{ic}[k + 1u];"));
        }
        body.push(format!(
            "    {{ PRECISE real3 q_ao = qs - a_ao.xyz; PRECISE real e = {}; if (e < ds) {{ ds = e; ts = cull_threshold(ds, ms, {}); }} }}",
            g.call, g.rel
        ));
        body.push("}".to_string());
        body.push("PRECISE real3 off = qs - qc;".to_string());
        body.push(
            "PRECISE real h_lo = max(sqrt(dot3(off, off)) * real(0.9990234375) - ms, real(0.0));"
                .to_string(),
        );
        body.push(format!(
            "bool st = ts * ts < {r} * {r} + h_lo * h_lo;",
            r = self.reach
        ));
        for s in 0..samples {
            body.push(format!(
                "if (s == {s}u) {{ d{s} = ds; t{s} = ts; settled{s} = st; }}"
            ));
        }
        out.extend(body.into_iter().map(|l| format!("    {l}")));
        out.push("}".to_string());
        out
    }
}

impl AoGroup {
    fn node(&self, n: &str, half: &str) -> String {
        format!("sd{}[{}u + 2u * {n}{half}]", self.nodes.0, self.nodes.1)
    }

    /// The items of the leaf whose second word is `w`, each offered to every sample.
    fn leaf(&self, samples: u32, indent: &str) -> Vec<String> {
        let (ic, at) = self.items;
        let v4 = self.v4;
        let mut out = vec![
            "for (uint j = w >> 3; j < (w >> 3) + (w & 7u); j++) {".to_string(),
            format!("    uint k = {at}u + {}u * j;", self.stride),
            format!("    {v4} a_ao = sd{ic}[k];"),
        ];
        if self.uses_b {
            out.push(format!("    {v4} b_ao = sd{ic}[k + 1u];"));
        }
        for s in 0..samples {
            out.push(format!(
                "    {{ PRECISE real3 q_ao = q{s} - a_ao.xyz; PRECISE real e = {}; if (e < d{s}) {{ d{s} = e; t{s} = cull_threshold(d{s}, m{s}, {}); }} }}",
                self.call, self.rel
            ));
        }
        out.push("}".to_string());
        out.into_iter().map(|l| format!("{indent}{l}")).collect()
    }
}

/// `ambient_occlusion` (ao.glsl) over the group with `samples` samples: the sample points and
/// their culling state as `map` sets them up; each sample's cell list where the group has a
/// grid ([`AoGrid`]), else a near-first descent from the first sample (for tight thresholds);
/// then (with a grid, only where some sample is not settled) every node depth-first, culled
/// where it culls every sample; then the same sum in the same order as ao.glsl.
pub fn ao_group_code(g: &AoGroup, samples: u32) -> String {
    let mut o = String::new();
    o.push_str("// ao.glsl's ambient_occlusion for a scene whose field is one group: its samples' distances\n");
    o.push_str(
        "// in one walk of the group's BVH (src/codegen/map/ao.rs), each the minimum map finds.\n",
    );
    o.push_str("real ambient_occlusion(real3 p, real3 n) {\n");
    for s in 0..samples {
        let _ = writeln!(o, "    PRECISE real h{s} = AO_SPACING * real({}u);", s + 1);
        let _ = writeln!(o, "    PRECISE real3 q{s} = p + n * h{s};");
        let _ = writeln!(o, "    PRECISE real d{s} = {};", g.big);
        let _ = writeln!(
            o,
            "    PRECISE real m{s} = cull_margin(q{s}, {}, {});",
            g.scale, g.rel
        );
        let _ = writeln!(
            o,
            "    PRECISE real t{s} = cull_threshold(d{s}, m{s}, {});",
            g.rel
        );
    }
    if let Some(grid) = &g.grid {
        // Each sample's list first; the walk only where some sample's list leaves it open
        // (CULL_WHERE: a SIMD vector whose every lane is settled skips it).
        let _ = writeln!(
            o,
            "    // Cell lists ({} cells): the list of the cell under each sample.",
            grid.cells_label
        );
        for l in grid.lists(g, samples) {
            let _ = writeln!(o, "    {l}");
        }
        let settled: Vec<String> = (0..samples).map(|s| format!("settled{s}")).collect();
        let _ = writeln!(o, "    CULL_WHERE(!({})) {{", settled.join(" && "));
        o.push_str("    uint g = 0xffffffffu;\n    uint w = 0u;\n");
    } else {
        o.push_str("    uint g = 0u;\n");
        descent(g, samples, &mut o);
    }
    walk(g, samples, &mut o);
    if g.grid.is_some() {
        o.push_str("    }\n");
    }
    o.push_str("    PRECISE real occ = real(0.0);\n    PRECISE real wt = real(1.0);\n");
    for s in 0..samples {
        let _ = writeln!(
            o,
            "    occ = occ + (h{s} - d{s}) * wt;\n    wt = wt * real(0.5);"
        );
    }
    o.push_str(
        "    PRECISE real a = clamp_r(real(1.0) - AO_STRENGTH * occ, real(0.0), real(1.0));\n",
    );
    o.push_str("    return a;\n}\n");
    o
}

/// The near-first descent from the first sample to a leaf, whose items every sample takes.
fn descent(g: &AoGroup, samples: u32, o: &mut String) {
    let v4 = g.v4;
    let _ = writeln!(o, "    uint w = uint({}.w);", g.node("g", " + 1u"));
    o.push_str("    while ((w & 7u) == 0u) {\n        uint l = g + 1u;\n");
    let _ = writeln!(o, "        {v4} llo = {};", g.node("l", ""));
    let _ = writeln!(o, "        {v4} lhi = {};", g.node("l", " + 1u"));
    o.push_str("        uint r = uint(llo.w);\n");
    let _ = writeln!(
        o,
        "        bool left = cull_box_d2(q0, llo.xyz, lhi.xyz) <= cull_box_d2(q0, {}.xyz, {}.xyz);",
        g.node("r", ""),
        g.node("r", " + 1u")
    );
    o.push_str("        g = left ? l : r;\n");
    let _ = writeln!(o, "        w = uint({}.w);\n    }}", g.node("g", " + 1u"));
    for l in g.leaf(samples, "    ") {
        let _ = writeln!(o, "{l}");
    }
}

/// Every node depth-first (but the descent's leaf `g`), culled where it culls every sample.
fn walk(g: &AoGroup, samples: u32, o: &mut String) {
    let v4 = g.v4;
    let _ = writeln!(o, "    uint nn = 0u;\n    while (nn < {}u) {{", g.nn);
    o.push_str("        if (nn == g) { nn = nn + 1u; continue; }\n");
    let _ = writeln!(o, "        {v4} lo = {};", g.node("nn", ""));
    let _ = writeln!(o, "        {v4} hi = {};", g.node("nn", " + 1u"));
    let culls: Vec<String> = (0..samples)
        .map(|s| format!("cull_box(q{s}, lo.xyz, hi.xyz, t{s})"))
        .collect();
    let _ = writeln!(
        o,
        "        if ({}) {{ nn = uint(lo.w); continue; }}",
        culls.join(" && ")
    );
    o.push_str("        w = uint(hi.w);\n");
    for l in g.leaf(samples, "        ") {
        let _ = writeln!(o, "{l}");
    }
    o.push_str("        nn = (w & 7u) != 0u ? uint(lo.w) : nn + 1u;\n    }\n");
}
