//! The groups of culled unions: their BVH nodes, primitives and cell lists in the scene data,
//! and the GLSL that walks them (`culled_union` in src/cpu/sdf.rs).

use glam::DVec3;

use super::prim::pack;
use super::{DataAt, DataLimits, Gen};
use crate::plan::cull;
use crate::plan::tree::{Group, Item, LNode, Op};
use crate::scene::{Prim, PrimKind};

/// Where a placed group's data lies and how its items are laid out.
struct Layout<'p> {
    /// The union's node index (the suffix of its variables).
    i: usize,
    /// The point variable.
    p: &'p str,
    /// `vec4` or `dvec4`.
    v4: &'static str,
    /// The primitive's call on `q{i}` (and `b{i}`).
    call: String,
    /// Items carry a second element (the primitive's other parameters).
    uses_b: bool,
    /// Elements per item.
    stride: usize,
    /// BVH nodes.
    nn: usize,
    /// Chunk and first element of the nodes.
    nc: usize,
    nodes_at: usize,
    /// Chunk and first element of the items.
    ic: usize,
    items_at: usize,
}

impl Layout<'_> {
    /// Element `half` (`""` or `" + 1u"`) of BVH node `n`.
    fn node(&self, n: &str, half: &str) -> String {
        format!("sd{}[{}u + 2u * {n}{half}]", self.nc, self.nodes_at)
    }
}

/// Most members of a group evaluated one after the other, in the code, when the scene data has
/// no room for the group; a larger group without room is refused ([`data_full`]).
pub const INLINE_MAX: usize = 256;

/// The refusal of a group of `n` primitives whose `need` bytes do not fit beside the `used`
/// bytes of scene data already placed, naming the limit.
fn data_full(kind: PrimKind, n: usize, need: usize, used: usize, limits: DataLimits) -> String {
    let mib = |b: usize| b as f64 / f64::from(1 << 20);
    format!(
        "the scene data of its culled unions does not fit: a {} group of {n} primitives \
         needs {:.1} MiB beside the {:.1} MiB placed, and a kernel's scene data is at most {} \
         storage buffers of {} MiB (the Vulkan minimums of maxPerStageDescriptorStorageBuffers, \
         less the output buffer, and maxStorageBufferRange); use fewer primitives (groups of \
         at most {INLINE_MAX} are written into the kernel instead)",
        kind.name,
        mib(need),
        mib(used),
        limits.chunks,
        mib(limits.chunk_bytes),
    )
}

/// BVH nodes as scene data, two elements each: (lo, skip), (hi, 8 · start + count) — the layout
/// the group walks and the exact spheres' walk read. `nodes` yields (lo, hi, skip, start, end).
pub(super) fn bvh_data(
    nodes: impl Iterator<Item = (DVec3, DVec3, u32, u32, u32)>,
    len: usize,
) -> Vec<f64> {
    let mut out = Vec::with_capacity(len * 8);
    for (lo, hi, skip, start, end) in nodes {
        out.extend([lo.x, lo.y, lo.z, f64::from(skip)]);
        out.extend([hi.x, hi.y, hi.z, f64::from(8 * start + (end - start))]);
    }
    out
}

/// The primitive of a group item and its material id.
fn item_prim(item: &Item<f64>) -> (&Prim<f64>, u32) {
    match &item.prim.op {
        Op::Prim { prim, mat } => (prim, *mat),
        other => unreachable!("a group holds primitives, not {other:?}"),
    }
}

impl Gen<'_> {
    /// A group of a culled union: its BVH nodes and primitives in the scene data, and the walk
    /// over them (`culled_union` in src/cpu/sdf.rs). Without room in the scene data, its members
    /// are evaluated one by one (same result).
    pub(super) fn group(
        &mut self,
        i: usize,
        group: &Group<f64>,
        p: &str,
        take: &dyn Fn(&str, &str, &str) -> String,
    ) {
        let v4 = self.lit.v4();
        let nn = group.nodes.len();
        let ni = group.items.len();
        let first = item_prim(&group.items[0]).0;
        let packed = pack(first, &i.to_string());
        let call = format!(
            "sd_{}(q{i}, {})",
            group.kind.name,
            packed.call_args.join(", ")
        );
        let uses_b = !packed.rest.is_empty();
        let stride = 1 + usize::from(uses_b) + usize::from(self.track);
        let (nodes, items) = self.group_data(group, uses_b);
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
            self.data_rollback(&saved);
            if ni > INLINE_MAX {
                // A member's code is some 200 bytes of GLSL: a million of them would take
                // minutes and gigabytes to compile.
                if self.too_large.is_none() {
                    let e = self.elem_bytes();
                    let used: usize = self.data.iter().map(|c| c.len() / 4).sum();
                    let need = (nn * 2 + ni * stride) * e;
                    self.too_large = Some(data_full(group.kind, ni, need, used * e, self.limits));
                }
                return;
            }
            // No room: the members one by one, unguarded (each with its translation).
            for item in &group.items {
                let translated = item.translate.map(|at| LNode {
                    at,
                    op: Op::Translate {
                        offset: item.offset,
                        child: Box::new(item.prim.clone()),
                    },
                });
                let (dc, mc) = self.node(translated.as_ref().unwrap_or(&item.prim), p);
                let t = take(&dc, &mc, &format!("{}u", item.child));
                self.line(t);
            }
            return;
        };
        self.prims.insert(group.kind);
        let ao_call = format!(
            "sd_{}(q_ao, {})",
            group.kind.name,
            pack(first, "_ao").call_args.join(", ")
        );
        self.placed_group = (ni <= super::AO_WALK_MAX_ITEMS).then(|| super::AoGroup {
            call: ao_call,
            uses_b,
            stride,
            nn,
            nodes: (nc, nodes_at),
            items: (ic, items_at),
            v4,
            scale: String::new(),
            rel: String::new(),
            big: String::new(),
            grid: None,
        });
        let (rlo, rhi) = (self.v(group.nodes[0].lo), self.v(group.nodes[0].hi));
        let l = Layout {
            i,
            p,
            v4,
            call,
            uses_b,
            stride,
            nn,
            nc,
            nodes_at,
            ic,
            items_at,
        };
        let grid = group.grid.as_ref().and_then(|g| {
            self.grid_data(&g.plan)
                .map(|(cells, entries)| (g, cells, entries))
        });
        self.line(format!(
            "CULL_WHERE(!cull_box({p}, {rlo}, {rhi}, t{i})) {{ // {} group of {ni}: BVH of {nn} nodes at sd{nc}[{nodes_at}], primitives at sd{ic}[{items_at}]",
            group.kind.name
        ));
        // The items of the leaf whose second word is w{i}.
        let mut leaf = Vec::new();
        leaf.push(format!(
            "for (uint j{i} = w{i} >> 3; j{i} < (w{i} >> 3) + (w{i} & 7u); j{i}++) {{"
        ));
        leaf.push(format!("    uint k{i} = {items_at}u + {stride}u * j{i};"));
        leaf.extend(self.item_code(&l, ic, take));
        leaf.push("}".to_string());
        if let Some((g, cells, entries)) = &grid {
            self.cell_lists_code(&l, &g.plan, *cells, *entries, take);
            let ao_grid = self.ao_grid(&g.plan, *cells, *entries, (&rlo, &rhi));
            if let Some(ao) = self.placed_group.as_mut() {
                ao.grid = Some(ao_grid);
            }
        }
        self.descent_code(&l, &leaf, grid.is_some());
        self.walk_code(&l, &leaf, grid.is_some());
        self.line("}");
    }

    /// The group's data: nodes (lo, skip), (hi, 8 · start + count); items (offset, p0)[, params]
    /// [, (mat, child)].
    fn group_data(&self, group: &Group<f64>, uses_b: bool) -> (Vec<f64>, Vec<f64>) {
        let nn = group.nodes.len();
        let ni = group.items.len();
        let stride = 1 + usize::from(uses_b) + usize::from(self.track);
        // Nodes: (lo, skip), (hi, 8 · start + count); items: (offset, p0)[, params][, (mat, child)].
        let nodes = bvh_data(
            group
                .nodes
                .iter()
                .map(|n| (n.lo.f64(), n.hi.f64(), n.skip, n.start, n.end)),
            nn,
        );
        let mut items = Vec::with_capacity(ni * stride * 4);
        for item in &group.items {
            let o = item.offset;
            let (prim, mat) = item_prim(item);
            let packed = pack(prim, "");
            items.extend([o.x, o.y, o.z, packed.first]);
            if uses_b {
                let mut rest = [0.0; 4];
                rest[..packed.rest.len()].copy_from_slice(&packed.rest);
                items.extend(rest);
            }
            if self.track {
                items.extend([f64::from(mat), f64::from(item.child), 0.0, 0.0]);
            }
        }
        (nodes, items)
    }

    /// The distance of the item whose data starts at sd{chunk}[k{i}], offered to the minimum.
    fn item_code(
        &self,
        l: &Layout,
        chunk: usize,
        take: &dyn Fn(&str, &str, &str) -> String,
    ) -> Vec<String> {
        let (i, p, v4, call) = (l.i, l.p, l.v4, &l.call);
        let mut body = vec![format!("    {v4} a{i} = sd{chunk}[k{i}];")];
        if l.uses_b {
            body.push(format!("    {v4} b{i} = sd{chunk}[k{i} + 1u];"));
        }
        body.push(format!("    PRECISE real3 q{i} = {p} - a{i}.xyz;"));
        body.push(format!("    PRECISE real e{i} = {call};"));
        let (mat, child) = if self.track {
            let id = l.stride - 1;
            body.push(format!("    {v4} id{i} = sd{chunk}[k{i} + {id}u];"));
            (format!("uint(id{i}.x)"), format!("uint(id{i}.y)"))
        } else {
            ("0u".to_string(), "0u".to_string())
        };
        body.push(format!("    {}", take(&format!("e{i}"), &mat, &child)));
        body
    }

    /// The cell lists (sdf.rs culled_union): the list of the cell holding p, or of the grid's
    /// cell nearest to it, gives the first threshold; inside the grid and below the reach it is
    /// the answer. Opens the block the descent and the walk run in otherwise.
    fn cell_lists_code(
        &mut self,
        l: &Layout,
        g: &cull::GroupGrid,
        (cc, cells_at): DataAt,
        (ec, entries_at): DataAt,
        take: &dyn Fn(&str, &str, &str) -> String,
    ) {
        let (i, p, v4, stride) = (l.i, l.p, l.v4, l.stride);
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
            "        uint k{i} = {}u + {stride}u * uint(sd{ec}[{entries_at}u + (j{i} >> 2)][j{i} & 3u]);",
            l.items_at
        ));
        for line in self.item_code(l, l.ic, take) {
            self.line(format!("    {line}"));
        }
        self.line("    }");
        let reach = reach_rounded_down(g);
        self.line(format!(
            "    CULL_WHERE(!(gin{i} && t{i} < {})) {{",
            self.s(reach)
        ));
    }

    /// What the AO's walk needs of the group's grid ([`super::AoGrid`]).
    fn ao_grid(
        &self,
        g: &cull::GroupGrid,
        cells: DataAt,
        entries: DataAt,
        (lo, hi): (&str, &str),
    ) -> super::AoGrid {
        let [nx, ny, nz] = g.dims;
        super::AoGrid {
            origin: self.v3(g.origin),
            inv_cell: self.s(1.0 / g.cell),
            dims: g.dims,
            cells,
            entries,
            reach: self.s(reach_rounded_down(g)),
            root: (lo.to_string(), hi.to_string()),
            cells_label: format!("{nx}×{ny}×{nz}"),
        }
    }

    /// Near-first: descend to the leaf nearer to p at every level and take its items first, for
    /// a tight threshold (with a grid, only where the cell's list is empty).
    fn descent_code(&mut self, l: &Layout, leaf: &[String], grid: bool) {
        let (i, p, v4) = (l.i, l.p, l.v4);
        // Each invocation walks on its own: walking per subgroup (a node skipped only when
        // every invocation culls it, subgroupAll) kept the scene data reads uniform but made
        // 4096 spheres 1.35× slower on lavapipe; trying first the primitive the invocation
        // found nearest in its previous evaluation (instead of the descent) was 1.45× slower.
        // Iterations matter on llvmpipe beyond their cost: it ends every loop of an invocation
        // once all its loops together ran 65535 iterations (the shared limiter of gallivm,
        // LP_MAX_TGSI_LOOP_ITERATIONS), so a walk must stay short: a depth-first walk from no
        // threshold at all would not.
        let first_word = format!("uint({}.w)", l.node(&format!("g{i}"), " + 1u"));
        if grid {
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
            l.node(&format!("l{i}"), "")
        ));
        self.line(format!(
            "        {v4} lhi{i} = {};",
            l.node(&format!("l{i}"), " + 1u")
        ));
        self.line(format!("        uint r{i} = uint(llo{i}.w);"));
        self.line(format!(
            "        bool left{i} = cull_box_d2({p}, llo{i}.xyz, lhi{i}.xyz) <= cull_box_d2({p}, {}.xyz, {}.xyz);",
            l.node(&format!("r{i}"), ""),
            l.node(&format!("r{i}"), " + 1u")
        ));
        self.line(format!("        g{i} = left{i} ? l{i} : r{i};"));
        self.line(format!(
            "        w{i} = uint({}.w);",
            l.node(&format!("g{i}"), " + 1u")
        ));
        self.line("    }");
        for line in leaf {
            self.line(format!("    {line}"));
        }
        if grid {
            self.line("    }");
        }
    }

    /// Then every node depth-first, skipping the subtrees it culls.
    fn walk_code(&mut self, l: &Layout, leaf: &[String], grid: bool) {
        let (i, p, v4, nn) = (l.i, l.p, l.v4, l.nn);
        self.line(format!("    uint n{i} = 0u;"));
        self.line(format!("    while (n{i} < {nn}u) {{"));
        self.line(format!(
            "        if (n{i} == g{i}) {{ n{i} = n{i} + 1u; continue; }}"
        ));
        self.line(format!(
            "        {v4} lo{i} = {};",
            l.node(&format!("n{i}"), "")
        ));
        self.line(format!(
            "        {v4} hi{i} = {};",
            l.node(&format!("n{i}"), " + 1u")
        ));
        self.line(format!(
            "        if (cull_box({p}, lo{i}.xyz, hi{i}.xyz, t{i})) {{ n{i} = uint(lo{i}.w); continue; }}"
        ));
        self.line(format!("        w{i} = uint(hi{i}.w);"));
        for line in leaf {
            self.line(format!("        {line}"));
        }
        self.line(format!(
            "        n{i} = (w{i} & 7u) != 0u ? uint(lo{i}.w) : n{i} + 1u;"
        ));
        self.line("    }");
        if grid {
            self.line("    }");
        }
    }

    /// The scene data of a group's grid: the cells' (first entry, count) pairs, two cells to an
    /// element, and the entries, the item positions of the lists, four to an element (exact
    /// in either precision: a group has at most [`cull::GROUP_MAX`] items). Returns where the
    /// cells and the entries are, or `None` (no grid: the BVH alone) when they do not fit.
    /// The entries were once copies of their items' data (16 bytes or more each, against 4):
    /// 100 000 spheres needed 130 MB of scene data that way.
    pub(super) fn grid_data(&mut self, grid: &cull::GroupGrid) -> Option<(DataAt, DataAt)> {
        let mut cells = Vec::with_capacity(grid.cells.len().div_ceil(2) * 4);
        for &(first, count) in &grid.cells {
            cells.extend([f64::from(first), f64::from(count)]);
        }
        cells.resize(grid.cells.len().div_ceil(2) * 4, 0.0);
        let saved = self.data_mark();
        let cells_at = self.alloc(cells.len() / 4)?;
        self.data[cells_at.0].extend_from_slice(&cells);
        drop(cells);
        let Some(entries_at) = self.alloc(grid.entries.len().div_ceil(4)) else {
            self.data_rollback(&saved);
            return None;
        };
        let chunk = &mut self.data[entries_at.0];
        chunk.extend(grid.entries.iter().map(|&e| f64::from(e)));
        chunk.resize(chunk.len().next_multiple_of(4), 0.0);
        Some((cells_at, entries_at))
    }
}

/// A grid's reach rounded down, as `Grid::of` rounds it for the CPU reference: what the map's
/// and the AO's tests compare with.
fn reach_rounded_down(g: &cull::GroupGrid) -> f64 {
    g.reach * (1.0 - 4.0 * f64::from(f32::EPSILON))
}
