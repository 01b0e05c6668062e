//! Bounds culling, planned once per scene in f64 and shared by the CPU reference
//! ([`crate::cpu::program`], [`crate::cpu::sdf`]) and the generated kernel (`src/codegen/map/`), so
//! both skip exactly the same work in the same order.
//!
//! **Lower bounds.** [`lower_bounds`] gives each node a [`LowerBound`]: a box `B` (and for twists
//! and bends a radial factor) such that wherever `dist(p, B) > 0` the node's distance field at
//! `p` is at least `dist(p, B) · factor(p)`. Exact primitives are bounded by their boxes; unions
//! by the hull of their children; intersections and subtractions by one operand; smooth unions by
//! the hull grown by how far their fold can lie below the smallest child
//! ([`crate::scene::analysis::smooth_union_depth`]); rounding, onion and displacement grow the box by their offsets;
//! translations, rotations, scales, mirrors and repetitions move it as they move the surface.
//! A twist or bend rescales its field by `stretch(R) / stretch(r)` beyond its reach `R` (see
//! [`crate::scene::NodeInfo::reach`]); since `stretch(r) ≤ 1 + |k|·r`, its field is at least
//! `dist(p, B) · min(1, stretch(R) / (1 + |k|·r))`, the radial factor. A node with no usable
//! bound (a tilted plane, a union holding one) gets `None`.
//!
//! **Culled unions.** A union's children are evaluated in a planned order ([`UnionPlan`]): the
//! unbounded ones first, then single primitives, then groups of many primitives of one kind
//! looked up in a uniform grid of cell lists ([`GroupGrid`]) and, where the lists do not settle
//! the minimum, walked through a bounding-volume hierarchy ([`GroupPlan`], stackless, skip
//! pointers), then the remaining (costly) subtrees, each behind its bound. A child or BVH node is skipped when its
//! lower bound exceeds `max(best, 0) · (1 + rel) + rel · (|p|₁ + scale)`, `best` being the
//! distance found so far and `rel` 128 ulps of the precision: the margin covers the rounding of
//! the bound and of the child's own distance, so a skipped child could not have been the
//! minimum. Taking the minimum by (distance, child index) — a tie goes to the earlier child, as
//! in the plain left-to-right fold — makes the result independent of the order, so a culled
//! union returns exactly (bit for bit, material included) what the plain fold returns, for every
//! finite point and finite distances below [`crate::plan::BIG`].
//!
//! **Ray bounds.** [`ray_bounds`] grows the root's box by the largest distance at which the
//! marcher can still report a hit (`L · max(floor, rel · far)`) plus a margin: a primary ray
//! whose segment `[0, far]` misses that box cannot hit anything, so it is not marched, and one
//! that has left it cannot hit anything further on, so its march ends there as a miss (its
//! colour is the background either way; only its depth and step count differ from the plain
//! march's).

use glam::DVec3;

use crate::scene::analysis::{Aabb, bend_stretch, shear_norm, smooth_union_depth};
use crate::scene::{Analysis, Node, Prim, PrimKind, Scene};

/// Smallest number of same-kind single primitives of a union that is walked through a BVH
/// (fewer are evaluated one after the other).
pub const GROUP_MIN: usize = 64;

/// Most primitives in one group: larger sets are split into compact groups of at most this
/// many. Every group is a walk in the generated code, so fewer, larger groups keep the kernel
/// small: with groups of 64, 4096 spheres took 42 s to compile and 13 s to become a pipeline on
/// lavapipe, and each evaluation checked 64 group roots; with groups of 65536, 300 000 spheres
/// (8 groups, 130 000 SPIR-V words) kept llvmpipe compiling past the 60 s fence timeout of the
/// first dispatch, and 1 000 000 (16 groups) for minutes (docs/scale.md). 2²¹ is the most the
/// kernel's float words hold exactly: a BVH leaf's `8 · start + count` stays below 2²⁴.
pub const GROUP_MAX: usize = 1 << 21;

/// Fewest guarded (costly, bounded) children of a union, without a group, for which culling is
/// planned. Culling a small union costs more than it saves: on the seed scene (four children,
/// the twisted column guarded) it made the render 1.5× slower on lavapipe (421 ms against 278 ms
/// GPU time at 1024×768), the bookkeeping of the running minimum and the guard outweighing the
/// column evaluations it skipped.
pub const GUARDED_MIN: usize = 8;

/// Most primitives in one BVH leaf.
pub const LEAF_SIZE: usize = 4;

/// The culling margin in ulps of the marcher's precision (see the module documentation).
pub const MARGIN_ULPS: f64 = 128.0;

/// The relative culling margin of a precision: [`MARGIN_ULPS`] × its machine epsilon.
pub fn margin_rel(f64_precision: bool) -> f64 {
    if f64_precision {
        MARGIN_ULPS * f64::EPSILON
    } else {
        MARGIN_ULPS * f64::from(f32::EPSILON)
    }
}

/// The radial factor of a twist's or bend's lower bound: `min(1, stretch / (1 + rate · r))`,
/// `r` the distance of `p − centre` from the warp axis (measured in the `plane` axes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Radial {
    /// The warp's origin in the space of the bound.
    pub centre: DVec3,
    /// The two axes across the warp axis.
    pub plane: (usize, usize),
    /// `|rate|` of the warp, in the space of the bound.
    pub rate: f64,
    /// `stretch(R)` at the warp's reach `R`.
    pub stretch: f64,
}

/// A lower bound of a node's distance field (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowerBound {
    /// The box; sides may be infinite.
    pub aabb: Aabb,
    /// The radial factor of a twist or bend.
    pub radial: Option<Radial>,
}

impl LowerBound {
    fn boxed(aabb: Aabb) -> Option<LowerBound> {
        let some_side_finite = (0..3).any(|i| aabb.min[i].is_finite() || aabb.max[i].is_finite());
        some_side_finite.then_some(LowerBound { aabb, radial: None })
    }

    /// Largest absolute finite coordinate of the box (0 when it has none).
    pub fn scale(&self) -> f64 {
        let mut s = 0.0f64;
        for i in 0..3 {
            for v in [self.aabb.min[i], self.aabb.max[i]] {
                if v.is_finite() {
                    s = s.max(v.abs());
                }
            }
        }
        if let Some(r) = &self.radial {
            s = s.max(r.centre.abs().max_element());
        }
        s
    }
}

/// A child of a union that is a single bounded primitive, possibly translated (material
/// assignments around it do not count).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Single {
    /// The primitive kind.
    pub kind: PrimKind,
    /// The translation (zero when there is none).
    pub offset: DVec3,
    /// Whether there is a translation node.
    pub translated: bool,
    /// Pre-order index of the primitive node.
    pub prim: usize,
}

/// One step of a culled union.
#[derive(Debug, Clone, PartialEq)]
pub enum Part {
    /// One child, evaluated unless its guard culls it.
    Child {
        /// Position of the child in the union.
        child: usize,
        /// Pre-order index of the child node.
        node: usize,
        /// The bound it is skipped by (`None`: always evaluated).
        guard: Option<LowerBound>,
    },
    /// Many single primitives of one kind, walked through a BVH.
    Group(GroupPlan),
}

/// A primitive of a group.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroupItem {
    /// Position of the child in the union.
    pub child: usize,
    /// The primitive.
    pub single: Single,
}

/// A node of a group's BVH, in depth-first order. A leaf holds items `start..end` (in the
/// group's item order); an inner node has `start == end` and its children follow it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BvhNode {
    /// The box of everything below.
    pub aabb: Aabb,
    /// The node after this node's subtree (where the walk goes when this node is culled).
    pub skip: u32,
    /// First item of a leaf.
    pub start: u32,
    /// One past the last item of a leaf.
    pub end: u32,
}

impl BvhNode {
    /// True for leaves.
    pub fn is_leaf(&self) -> bool {
        self.end > self.start
    }
}

/// A group of single primitives of one kind with its BVH.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupPlan {
    /// The kind.
    pub kind: PrimKind,
    /// The items, in BVH leaf order.
    pub items: Vec<GroupItem>,
    /// The BVH nodes, depth-first.
    pub nodes: Vec<BvhNode>,
    /// The cell lists tried before the BVH, when they fit ([`GroupGrid`]).
    pub grid: Option<GroupGrid>,
}

/// Cell side of a group's grid as a share of the median longest side of its items' boxes.
pub const GRID_CELL_SHARE: f64 = 0.7;

/// Most grid cells per item of a group (the cell is grown until the grid fits).
pub const GRID_CELLS_PER_ITEM: usize = 32;

/// Most cell-list entries per item of a group (the cell is grown until the lists fit).
pub const GRID_ENTRIES_PER_ITEM: usize = 128;

/// Cell side of a thin group's grid (no thicker than two cells along some axis: a wall, a
/// floor of primitives) as a multiple of [`GRID_CELL_SHARE`]'s. Its lists then hold every item
/// within twice the distance, so that a point above the layer (the ambient occlusion's samples)
/// finds its nearest item in the list of the cell under it: unlisted items are farther than
/// `√(reach² + h²)`, `h` its distance from the group's box ([`GroupGrid::reach`]), and the
/// finer cell's reach leaves that bound below the nearest item wherever the point stands over
/// a gap between items. A coarser grid over a layer lists fewer entries, not more (the bench's
/// wall of 4096 spheres: 66×66×3 cells, 22 entries an item, against 132×132×4 and 70).
pub const GRID_CELL_THIN: f64 = 2.0;

/// Most cells or entries of one grid, whatever the item count (a grid's cells, 8 bytes each in
/// the scene data, then fill at most half a storage buffer of 128 MiB; its entries, 4 bytes, a
/// quarter; the first entry of a cell, a float word of the kernel, stays below 2²⁴).
pub const GRID_MAX: usize = 1 << 23;

/// A uniform grid over a group's box grown by one cell, listing for every cell the items whose
/// boxes come within [`GroupGrid::reach`] (one cell) of it, plus a slack for rounding; a thin
/// group's cells are coarser ([`GRID_CELL_THIN`]). At a point `p`
/// inside cell `c`, every item missing from `c`'s list is farther than `reach` from `p`, so once
/// the listed items give a threshold below `reach` the unlisted ones are culled by the same
/// criterion as a BVH node, and the BVH need not be walked: the result is the one the walk
/// gives, and so the plain fold's. Points outside the grid, or whose lists leave the threshold at
/// or above `reach` (points far from every item), walk the BVH. The grid costs a cell lookup and a
/// short loop where the BVH costs a walk of some 30 nodes: on lavapipe, whose SIMD lanes run each
/// loop until the slowest lane is done, that is what keeps 4096 primitives near the cost of 16.
#[derive(Debug, Clone, PartialEq)]
pub struct GroupGrid {
    /// Minimum corner of cell (0, 0, 0).
    pub origin: DVec3,
    /// Side of a cell.
    pub cell: f64,
    /// Cells along x, y and z.
    pub dims: [u32; 3],
    /// The distance beyond which unlisted items lie from every point of a cell. For a point `q`
    /// anywhere, with `c` the cell of `q` clamped into the group's box and `h` the distance from
    /// `q` to that box, every item missing from `c`'s list is farther than `√(reach² + h²)`
    /// (along an axis where `q` was clamped every item lies on the far side of `c`'s face).
    pub reach: f64,
    /// (first entry, entry count) of each cell, x fastest, then y, then z.
    pub cells: Vec<(u32, u32)>,
    /// Item positions (in the group's item order), ascending within each cell.
    pub entries: Vec<u32>,
}

/// Squared distance between two boxes (0 when they overlap).
fn box_box_d2(a: &Aabb, b: &Aabb) -> f64 {
    let q = (a.min - b.max).max(b.min - a.max).max(DVec3::ZERO);
    q.dot(q)
}

/// The grid of a group whose item boxes (in item order) are `boxes` and whose hull is `root`;
/// `None` when the boxes are not finite or no cell size keeps the grid within its limits.
fn build_grid(boxes: &[Aabb], root: &Aabb) -> Option<GroupGrid> {
    let n = boxes.len();
    if n == 0 || !root.is_finite() || boxes.iter().any(|b| !b.is_finite()) {
        return None;
    }
    let mut sides: Vec<f64> = boxes
        .iter()
        .map(|b| (b.max - b.min).max_element())
        .collect();
    sides.sort_by(f64::total_cmp);
    let ext = root.max - root.min;
    let scale = root.max_abs();
    let mut cell = (GRID_CELL_SHARE * sides[n / 2])
        .max(ext.max_element() / 4096.0)
        .max(scale * 1e-5);
    if !(cell.is_finite() && cell > 0.0) {
        return None;
    }
    if ext.min_element() <= 2.0 * cell {
        cell *= GRID_CELL_THIN;
    }
    let cells_max = (GRID_CELLS_PER_ITEM * n).min(GRID_MAX) as u64;
    let entries_max = (GRID_ENTRIES_PER_ITEM * n).min(GRID_MAX);
    'size: for _ in 0..64 {
        if cell > ext.max_element() {
            // Three cells an axis at most: a larger cell lists no fewer entries.
            return None;
        }
        let origin = root.min - DVec3::splat(cell);
        let dims = [0, 1, 2].map(|i| (((ext[i] + 2.0 * cell) / cell).ceil() as u32).max(1));
        let count: u64 = dims.iter().map(|&d| u64::from(d)).product();
        if count > cells_max {
            cell *= 1.25;
            continue;
        }
        // The slack covers the rounding of the cell lookup at run time (f32 at worst).
        let reach = cell;
        let extent = cell * f64::from(*dims.iter().max().expect("three axes"));
        let slack = 1e-3 * cell + 64.0 * f64::from(f32::EPSILON) * (scale + extent + cell);
        let within = reach + slack;
        let cell_box = |x: u32, y: u32, z: u32| {
            let min = origin + DVec3::new(f64::from(x), f64::from(y), f64::from(z)) * cell;
            Aabb {
                min,
                max: min + DVec3::splat(cell),
            }
        };
        let index_range = |lo: f64, hi: f64, d: u32| {
            let a = (lo / cell).floor().max(0.0) as u32;
            let b = ((hi / cell).floor().max(0.0) as u32).min(d - 1);
            a.min(d - 1)..=b
        };
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        for (item, b) in boxes.iter().enumerate() {
            let g = b.expand(within);
            let lo = g.min - origin;
            let hi = g.max - origin;
            for z in index_range(lo.z, hi.z, dims[2]) {
                for y in index_range(lo.y, hi.y, dims[1]) {
                    for x in index_range(lo.x, hi.x, dims[0]) {
                        if box_box_d2(b, &cell_box(x, y, z)) <= within * within {
                            let c = (z * dims[1] + y) * dims[0] + x;
                            pairs.push((c, item as u32));
                        }
                    }
                }
                if pairs.len() > entries_max {
                    // Far from fitting (the lists of the items so far, projected to all of
                    // them, twice the limit or more), grow the cell by the root of the excess
                    // (entries fall at least as the square of the cell where items are sparse):
                    // a million spheres made 64 tries of 8 million entries each, 10 s.
                    let projected = pairs.len() as f64 * n as f64 / (item + 1) as f64;
                    let excess = projected / entries_max as f64;
                    cell *= if excess >= 2.0 { excess.sqrt() } else { 1.25 };
                    continue 'size;
                }
            }
        }
        pairs.sort_unstable();
        let mut cells = vec![(0u32, 0u32); count as usize];
        for (k, &(c, _)) in pairs.iter().enumerate().rev() {
            let e = &mut cells[c as usize];
            *e = (k as u32, e.1 + 1);
        }
        return Some(GroupGrid {
            origin,
            cell,
            dims,
            reach,
            cells,
            entries: pairs.into_iter().map(|(_, item)| item).collect(),
        });
    }
    None
}

impl GroupPlan {
    /// Inner nodes on the longest path from the root to a leaf.
    pub fn depth(&self) -> usize {
        fn walk(nodes: &[BvhNode], i: usize) -> usize {
            if nodes[i].is_leaf() {
                0
            } else {
                let l = i + 1;
                let r = nodes[l].skip as usize;
                1 + walk(nodes, l).max(walk(nodes, r))
            }
        }
        walk(&self.nodes, 0)
    }
}

/// How one union is evaluated with culling.
#[derive(Debug, Clone, PartialEq)]
pub struct UnionPlan {
    /// The steps, in evaluation order; every child appears exactly once.
    pub parts: Vec<Part>,
    /// Largest absolute finite coordinate of the bounds (for the margin).
    pub scale: f64,
}

/// The lower bound of every node, in the pre-order of [`Analysis::nodes`].
pub fn lower_bounds(root: &Node, analysis: &Analysis) -> Vec<Option<LowerBound>> {
    let mut out = vec![None; analysis.nodes.len()];
    let mut index = 0;
    visit(root, analysis, &mut index, &mut out);
    out
}

fn hull(bounds: &[Option<LowerBound>]) -> Option<Aabb> {
    let mut h: Option<Aabb> = None;
    for b in bounds {
        let b = (*b)?;
        if b.radial.is_some() {
            return None;
        }
        h = Some(match h {
            None => b.aabb,
            Some(h) => h.union(b.aabb),
        });
    }
    h
}

fn volume(a: &Aabb) -> f64 {
    let e = a.max - a.min;
    e.x * e.y * e.z
}

fn visit(n: &Node, a: &Analysis, index: &mut usize, out: &mut [Option<LowerBound>]) {
    let me = *index;
    *index += 1;
    let mut kids = Vec::new();
    for (_, c) in n.children() {
        let ci = *index;
        visit(c, a, index, out);
        kids.push(out[ci]);
    }
    let info = &a.nodes[me];
    let first = kids.first().copied().flatten();
    let plain = |b: Option<LowerBound>| b.filter(|b| b.radial.is_none());
    let bound = match n {
        crate::scene::any_primitive!() => LowerBound::boxed(info.bounds),
        Node::Union(_) => hull(&kids).and_then(LowerBound::boxed),
        Node::SmoothUnion { k, children } => hull(&kids)
            .and_then(|h| LowerBound::boxed(h.expand(smooth_union_depth(*k, children.len())))),
        // max(a, b, ...) is at least each operand: bound by the tightest one.
        Node::Intersection(_) | Node::SmoothIntersection { .. } => kids
            .iter()
            .flatten()
            .copied()
            .filter(|b| b.radial.is_none())
            .min_by(|x, y| volume(&x.aabb).total_cmp(&volume(&y.aabb)))
            .or_else(|| kids.iter().flatten().copied().next()),
        Node::Subtract { .. } | Node::SmoothSubtract { .. } | Node::Material { .. } => first,
        Node::Translate { offset, .. } => first.map(|b| LowerBound {
            aabb: b.aabb.translated(*offset),
            radial: b.radial.map(|r| Radial {
                centre: r.centre + *offset,
                ..r
            }),
        }),
        Node::Rotate { axis, degrees, .. } => plain(first)
            .filter(|b| b.aabb.is_finite())
            .and_then(|b| LowerBound::boxed(b.aabb.rotated(*axis, *degrees))),
        Node::Scale { factor, .. } => first.map(|b| LowerBound {
            aabb: b.aabb.scaled(*factor),
            radial: b.radial.map(|r| Radial {
                centre: r.centre * *factor,
                rate: r.rate / factor,
                ..r
            }),
        }),
        Node::Twist { axis, rate, .. } => {
            plain(first).and_then(|b| warp_bound(b, axis.plane(), *rate, info.reach, shear_norm))
        }
        Node::Bend { rate, .. } => {
            plain(first).and_then(|b| warp_bound(b, (0, 1), *rate, info.reach, bend_stretch))
        }
        Node::Repeat { period, count, .. } => {
            plain(first).and_then(|b| LowerBound::boxed(b.aabb.repeated(*period, *count)))
        }
        Node::Mirror { axis, .. } => {
            plain(first).and_then(|b| LowerBound::boxed(b.aabb.mirrored(axis.index())))
        }
        Node::Round { radius, .. } => {
            plain(first).and_then(|b| LowerBound::boxed(b.aabb.expand(*radius)))
        }
        Node::Onion { thickness, .. } => {
            plain(first).and_then(|b| LowerBound::boxed(b.aabb.expand(*thickness)))
        }
        Node::Displace { amplitude, .. } => {
            plain(first).and_then(|b| LowerBound::boxed(b.aabb.expand(amplitude.abs())))
        }
    };
    out[me] = bound;
}

/// The bound of a twist or bend (axes `plane` across its axis) of a child bounded by `b`: the
/// child's box made round about the axis, with the radial factor of the warp's stretch at its
/// reach.
fn warp_bound(
    b: LowerBound,
    plane: (usize, usize),
    rate: f64,
    reach: Option<f64>,
    stretch: fn(f64) -> f64,
) -> Option<LowerBound> {
    let aabb = b.aabb.swept(plane);
    let radial = reach.map(|reach| Radial {
        centre: DVec3::ZERO,
        plane,
        rate: rate.abs(),
        stretch: stretch(rate.abs() * reach),
    });
    LowerBound::boxed(aabb).map(|l| LowerBound { radial, ..l })
}

/// The node under the wrappers a [`Single`] may have (materials, one translation), with that
/// translation and how many wrappers were passed (its pre-order offset).
fn unwrap_single(n: &Node) -> (&Node, Option<DVec3>, usize) {
    let mut n = n;
    let mut offset = None;
    let mut depth = 0;
    loop {
        match n {
            Node::Material { child, .. } => n = child,
            Node::Translate { offset: o, child } if offset.is_none() => {
                offset = Some(*o);
                n = child;
            }
            _ => return (n, offset, depth),
        }
        depth += 1;
    }
}

/// The child as a single (possibly translated) bounded primitive, if it is one.
pub fn single(n: &Node, index: usize) -> Option<Single> {
    let (n, offset, depth) = unwrap_single(n);
    let prim = Prim::<f64>::of(n).filter(Prim::groupable)?;
    Some(Single {
        kind: prim.kind(),
        offset: offset.unwrap_or(DVec3::ZERO),
        translated: offset.is_some(),
        prim: index + depth,
    })
}

/// The primitive under the wrappers [`single`] accepts (materials, one translation).
pub fn single_prim(n: &Node) -> &Node {
    unwrap_single(n).0
}

/// Pre-order index of the first leaf of the subtree at `index` (its first child's first leaf).
pub fn first_leaf(n: &Node, index: usize) -> usize {
    let mut n = n;
    let mut index = index;
    while let Some((_, c)) = n.children().into_iter().next() {
        n = c;
        index += 1;
    }
    index
}

/// Pre-order indices of the children (of a union or intersection at pre-order `index`).
pub fn child_indices(children: &[Node], index: usize) -> Vec<usize> {
    let mut i = index + 1;
    children
        .iter()
        .map(|c| {
            let me = i;
            i += c.node_count();
            me
        })
        .collect()
}

/// The culling plan of a union node at pre-order `index`, or `None` when culling would change
/// nothing or would not pay (fewer than two children; no group of [`GROUP_MIN`] primitives and
/// fewer than [`GUARDED_MIN`] guarded children).
pub fn plan_union(
    children: &[Node],
    index: usize,
    bounds: &[Option<LowerBound>],
) -> Option<UnionPlan> {
    if children.len() < 2 {
        return None;
    }
    let indices = child_indices(children, index);
    let mut unbounded = Vec::new();
    let mut singles: Vec<(usize, Single)> = Vec::new();
    let mut guarded = Vec::new();
    for (c, (child, &node)) in children.iter().zip(&indices).enumerate() {
        let plane = matches!(single_prim(child), Node::Plane { .. });
        match (bounds[node], single(child, node)) {
            // Planes are cheap and usually near: evaluated first, unguarded.
            (None, _) => unbounded.push(c),
            _ if plane => unbounded.push(c),
            (Some(_), Some(s)) => singles.push((c, s)),
            (Some(_), None) => guarded.push(c),
        }
    }
    let mut kinds: Vec<PrimKind> = singles.iter().map(|(_, s)| s.kind).collect();
    kinds.sort();
    kinds.dedup();
    let mut straight = Vec::new();
    let mut groups = Vec::new();
    for kind in kinds {
        let members: Vec<GroupItem> = singles
            .iter()
            .filter(|(_, s)| s.kind == kind)
            .map(|&(child, single)| GroupItem { child, single })
            .collect();
        if members.len() >= GROUP_MIN {
            split_groups(kind, members, bounds, &indices, &mut groups);
        } else {
            straight.extend(members.iter().map(|m| m.child));
        }
    }
    if groups.is_empty() && guarded.len() < GUARDED_MIN {
        return None;
    }
    straight.sort_unstable();
    let mut parts = Vec::new();
    let child = |c: usize, guard: bool| Part::Child {
        child: c,
        node: indices[c],
        guard: if guard { bounds[indices[c]] } else { None },
    };
    parts.extend(unbounded.iter().map(|&c| child(c, false)));
    parts.extend(straight.iter().map(|&c| child(c, false)));
    parts.extend(groups.into_iter().map(Part::Group));
    parts.extend(guarded.iter().map(|&c| child(c, true)));
    let scale = indices
        .iter()
        .filter_map(|&n| bounds[n])
        .map(|b| b.scale())
        .fold(0.0, f64::max);
    Some(UnionPlan { parts, scale })
}

/// Groups of at most [`GROUP_MAX`] members: a group too large is split in two along the longest
/// axis of its members' box centres (as a BVH node is), recursively, so each part is a compact
/// region with its own BVH.
fn split_groups(
    kind: PrimKind,
    mut members: Vec<GroupItem>,
    bounds: &[Option<LowerBound>],
    indices: &[usize],
    out: &mut Vec<GroupPlan>,
) {
    if members.len() <= GROUP_MAX {
        out.push(build_group(kind, members, bounds, indices));
        return;
    }
    let centre = |m: &GroupItem| {
        bounds[indices[m.child]]
            .expect("group members are bounded")
            .aabb
            .centre()
    };
    let mut lo = DVec3::splat(f64::INFINITY);
    let mut hi = DVec3::splat(f64::NEG_INFINITY);
    for m in &members {
        lo = lo.min(centre(m));
        hi = hi.max(centre(m));
    }
    let axis = longest_axis(hi - lo);
    members.sort_by(|a, b| {
        centre(a)[axis]
            .total_cmp(&centre(b)[axis])
            .then(a.child.cmp(&b.child))
    });
    let right = members.split_off(members.len() / 2);
    split_groups(kind, members, bounds, indices, out);
    split_groups(kind, right, bounds, indices, out);
}

fn longest_axis(ext: DVec3) -> usize {
    if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    }
}

fn build_group(
    kind: PrimKind,
    members: Vec<GroupItem>,
    bounds: &[Option<LowerBound>],
    indices: &[usize],
) -> GroupPlan {
    let boxes: Vec<Aabb> = members
        .iter()
        .map(|m| {
            bounds[indices[m.child]]
                .expect("group members are bounded")
                .aabb
        })
        .collect();
    let mut order: Vec<usize> = (0..members.len()).collect();
    let mut nodes = Vec::new();
    build_node(&boxes, &mut order, 0, &mut nodes);
    let items = order.iter().map(|&i| members[i]).collect();
    let in_item_order: Vec<Aabb> = order.iter().map(|&i| boxes[i]).collect();
    let grid = build_grid(&in_item_order, &nodes[0].aabb);
    GroupPlan {
        kind,
        items,
        nodes,
        grid,
    }
}

/// A BVH over `boxes` (depth-first, skip pointers, leaves of at most [`LEAF_SIZE`]) and the
/// item order of its leaves (positions into `boxes`).
pub fn bvh(boxes: &[Aabb]) -> (Vec<BvhNode>, Vec<usize>) {
    let mut order: Vec<usize> = (0..boxes.len()).collect();
    let mut nodes = Vec::new();
    build_node(boxes, &mut order, 0, &mut nodes);
    (nodes, order)
}

/// Builds the subtree over `order` (item positions `base..base + order.len()` once placed):
/// a leaf for few items, else a median split along the longest axis of the box centres.
fn build_node(boxes: &[Aabb], order: &mut [usize], base: u32, nodes: &mut Vec<BvhNode>) {
    let aabb = order
        .iter()
        .map(|&i| boxes[i])
        .reduce(Aabb::union)
        .expect("a BVH node holds items");
    let me = nodes.len();
    nodes.push(BvhNode {
        aabb,
        skip: 0,
        start: 0,
        end: 0,
    });
    if order.len() <= LEAF_SIZE {
        nodes[me].start = base;
        nodes[me].end = base + order.len() as u32;
    } else {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for &i in order.iter() {
            let c = boxes[i].centre();
            lo = lo.min(c);
            hi = hi.max(c);
        }
        let axis = longest_axis(hi - lo);
        // Stable order within equal centres keeps the plan deterministic.
        order.sort_by(|&a, &b| {
            boxes[a].centre()[axis]
                .total_cmp(&boxes[b].centre()[axis])
                .then(a.cmp(&b))
        });
        let mid = order.len() / 2;
        let (left, right) = order.split_at_mut(mid);
        build_node(boxes, left, base, nodes);
        build_node(boxes, right, base + mid as u32, nodes);
    }
    nodes[me].skip = nodes.len() as u32;
}

/// The box that rays must touch to be marched, before it is grown by the marcher's hit reach
/// (see the module documentation and [`crate::cpu::program::Program::ray_limit`]): the root's lower
/// bound grown by `1e-4 · (|eye| + scale + far)` against rounding in the ray test; `bounds` are
/// the scene's [`lower_bounds`]. `None` when culling is off, the root is unbounded on every side
/// or its bound has a radial factor.
pub fn ray_bounds(scene: &Scene, bounds: &[Option<LowerBound>]) -> Option<Aabb> {
    let s = &scene.settings;
    if !s.culling {
        return None;
    }
    let root = (*bounds.first()?)?;
    if root.radial.is_some() {
        return None;
    }
    let magnitude = scene.camera.eye.abs().max_element() + root.scale() + s.far;
    Some(root.aabb.expand(1e-4 * magnitude))
}

/// `BIG`-capped box sides (GLSL has no infinity literal; the kernel uses the same cap).
pub fn capped(v: DVec3) -> DVec3 {
    let big = crate::plan::BIG;
    v.clamp(DVec3::splat(-big), DVec3::splat(big))
}
