//! The lowered tree: what both backends execute — the scene tree with its parameters in the
//! marcher's precision `T`, materials resolved to ids on the leaves, warps with their far-field
//! reach, repetitions with the neighbours they check, unions with their culling plans and the
//! march's top unions. Built by [`super::lower`] once per render; the CPU reference evaluates it
//! (`src/cpu/sdf.rs`) and the GLSL emitter writes it out (`src/codegen/map/`, in `f64`, each value
//! a literal of the kernel's precision). Every node keeps its pre-order index in the scene tree
//! (the generated code's variable names and comments).

use super::cull::{self, LowerBound};
use crate::precision::real::Real;
use crate::precision::vec3::V3;
use crate::scene::{Prim, PrimKind};

/// The far-field rescaling of a twist or bend (see [`crate::scene::NodeInfo::reach`]).
#[derive(Debug, Clone, Copy)]
pub struct Reach<T> {
    /// R: the radius up to which the node's Lipschitz bound holds.
    pub radius: T,
    /// The stretch at R: `stretch(|rate| · R)`.
    pub stretch: T,
    /// Minimum corner of the warp's bounds (in its input space), capped at [`super::BIG`].
    pub lo: V3<T>,
    /// Maximum corner of the warp's bounds.
    pub hi: V3<T>,
}

/// One lowered node: its pre-order index in the scene tree and what it does.
#[derive(Debug, Clone)]
pub struct LNode<T> {
    /// Pre-order index of the scene node ([`crate::scene::Analysis::nodes`]; a material node
    /// lowers to its child, which keeps its own index).
    pub at: u32,
    /// The operation.
    pub op: Op<T>,
}

/// What a lowered node does. Leaves carry their material id.
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum Op<T> {
    /// A primitive with its material id.
    Prim {
        prim: Prim<T>,
        mat: u32,
    },
    Union(Vec<LNode<T>>),
    /// A union evaluated with culling (same result as `Union`, see [`super::cull`]).
    CulledUnion(Box<CulledUnion<T>>),
    /// A top union of the march's distance ([`super::march::TopUnion`]).
    MarchUnion(Box<MarchUnion<T>>),
    Intersection(Vec<LNode<T>>),
    Subtract(Box<LNode<T>>, Box<LNode<T>>),
    SmoothUnion {
        k: T,
        children: Vec<LNode<T>>,
    },
    SmoothIntersection {
        k: T,
        children: Vec<LNode<T>>,
    },
    SmoothSubtract {
        k: T,
        base: Box<LNode<T>>,
        cut: Box<LNode<T>>,
    },
    Translate {
        offset: V3<T>,
        child: Box<LNode<T>>,
    },
    /// Rows of the inverse rotation matrix.
    Rotate {
        rows: [V3<T>; 3],
        child: Box<LNode<T>>,
    },
    Scale {
        s: T,
        inv: T,
        child: Box<LNode<T>>,
    },
    Twist {
        axis: usize,
        plane: (usize, usize),
        rate: T,
        reach: Option<Reach<T>>,
        child: Box<LNode<T>>,
    },
    Bend {
        rate: T,
        reach: Option<Reach<T>>,
        child: Box<LNode<T>>,
    },
    /// Per axis: period (0 = none), 1/period, and for limited repetition (count−1)/2; the
    /// neighbours evaluated besides the own cell's copy (`src/cpu/repeat.rs`; `None`: none).
    Repeat {
        period: V3<T>,
        inv: V3<T>,
        half: Option<V3<T>>,
        near: Option<Near<T>>,
        child: Box<LNode<T>>,
    },
    Mirror {
        axis: usize,
        child: Box<LNode<T>>,
    },
    Round {
        r: T,
        child: Box<LNode<T>>,
    },
    Onion {
        t: T,
        child: Box<LNode<T>>,
    },
    Displace {
        amp: T,
        freq: T,
        child: Box<LNode<T>>,
    },
}

/// The radial factor of a [`Bound`] (a twist's or bend's, see [`cull::Radial`]).
#[derive(Debug, Clone, Copy)]
pub struct RadialBound<T> {
    /// The warp's origin.
    pub centre: V3<T>,
    /// The axes across the warp axis.
    pub plane: (usize, usize),
    /// `|rate|`.
    pub rate: T,
    /// `stretch(R)`.
    pub stretch: T,
}

/// A lower bound in the marcher's precision (a [`LowerBound`] with sides capped at
/// [`super::BIG`]).
#[derive(Debug, Clone, Copy)]
pub struct Bound<T> {
    /// Minimum corner.
    pub lo: V3<T>,
    /// Maximum corner.
    pub hi: V3<T>,
    /// Radial factor.
    pub radial: Option<RadialBound<T>>,
}

impl<T: Real> Bound<T> {
    /// The bound in precision `T`.
    pub fn of(b: &LowerBound) -> Bound<T> {
        Bound {
            lo: V3::of(cull::capped(b.aabb.min)),
            hi: V3::of(cull::capped(b.aabb.max)),
            radial: b.radial.map(|r| RadialBound {
                centre: V3::of(r.centre),
                plane: r.plane,
                rate: T::of(r.rate),
                stretch: T::of(r.stretch),
            }),
        }
    }
}

/// One primitive of a [`Group`]: `prim` evaluated at `p − offset`.
#[derive(Debug, Clone)]
pub struct Item<T> {
    /// The translation (zero when the child has none).
    pub offset: V3<T>,
    /// The primitive, with its material id.
    pub prim: LNode<T>,
    /// Position of the child in the union (ties go to the smaller).
    pub child: u32,
    /// Pre-order index of the child's translation node, when it has one.
    pub translate: Option<u32>,
}

/// A BVH node of a [`Group`] (see [`cull::BvhNode`]).
#[derive(Debug, Clone, Copy)]
pub struct GroupNode<T> {
    /// Minimum corner of the box.
    pub lo: V3<T>,
    /// Maximum corner of the box.
    pub hi: V3<T>,
    /// Node after the subtree.
    pub skip: u32,
    /// First item of a leaf.
    pub start: u32,
    /// One past the last item of a leaf (`start` for inner nodes).
    pub end: u32,
}

impl<T> GroupNode<T> {
    /// True for leaves.
    pub fn is_leaf(&self) -> bool {
        self.end > self.start
    }
}

/// Many single primitives of a union walked through a BVH.
#[derive(Debug, Clone)]
pub struct Group<T> {
    /// The kind of every item's primitive.
    pub kind: PrimKind,
    /// BVH nodes, depth-first.
    pub nodes: Vec<GroupNode<T>>,
    /// Items in leaf order.
    pub items: Vec<Item<T>>,
    /// The cell lists tried first ([`cull::GroupGrid`]).
    pub grid: Option<Grid<T>>,
}

/// A [`cull::GroupGrid`] in the marcher's precision.
#[derive(Debug, Clone)]
pub struct Grid<T> {
    /// Minimum corner of cell (0, 0, 0).
    pub origin: V3<T>,
    /// 1 / the cell side.
    pub inv_cell: T,
    /// The cells per axis.
    pub dims: [T; 3],
    /// The plan's grid (cell lookup and lists).
    pub plan: cull::GroupGrid,
    /// [`cull::GroupGrid::reach`], rounded down.
    pub reach: T,
}

impl<T: Real> Grid<T> {
    /// The grid in precision `T`.
    pub fn of(g: cull::GroupGrid) -> Grid<T> {
        Grid {
            origin: V3::of(g.origin),
            inv_cell: T::of(1.0 / g.cell),
            dims: g.dims.map(|d| T::of(f64::from(d))),
            reach: T::of(g.reach * (1.0 - 4.0 * f64::from(f32::EPSILON))),
            plan: g,
        }
    }

    /// The entries (item positions) listed for the cell holding `p` (or, outside the grid, for
    /// the grid's cell nearest to it), and whether `p` is inside the grid.
    pub fn lookup(&self, p: V3<T>) -> (&[u32], bool) {
        let q = (p - self.origin) * self.inv_cell;
        let mut inside = true;
        let mut at = [0usize; 3];
        for i in 0..3 {
            inside &= q[i] >= T::zero() && q[i] < self.dims[i];
            // NaN and negative values go to cell 0, as the kernel's min/max send them.
            let last = self.plan.dims[i] as usize - 1;
            at[i] = (q[i].floor().max(T::zero()).f64() as usize).min(last);
        }
        let [nx, ny, _] = self.plan.dims.map(|d| d as usize);
        let (first, count) = self.plan.cells[(at[2] * ny + at[1]) * nx + at[0]];
        (
            &self.plan.entries[first as usize..(first + count) as usize],
            inside,
        )
    }
}

/// One step of a [`CulledUnion`].
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum UnionPart<T> {
    /// A child, skipped when its guard culls it.
    Child {
        child: u32,
        guard: Option<Bound<T>>,
        node: LNode<T>,
    },
    /// A group.
    Group(Group<T>),
}

/// A union evaluated in a planned order with culling ([`cull::UnionPlan`]).
#[derive(Debug, Clone)]
pub struct CulledUnion<T> {
    /// The steps in evaluation order.
    pub parts: Vec<UnionPart<T>>,
    /// Scale of the absolute margin.
    pub scale: T,
    /// The relative margin.
    pub rel: T,
    /// Material id before any child is taken (the union's first leaf's).
    pub first_mat: u32,
}

/// One child of a [`MarchUnion`] ([`super::march::MarchChild`]).
#[derive(Debug, Clone)]
pub struct MarchPart<T> {
    /// Pre-order index (ties go to the smaller).
    pub order: u32,
    /// `1 / L` of the child.
    pub inv_lipschitz: T,
    /// `L` of the child.
    pub lipschitz: T,
    /// The bound it is skipped behind.
    pub guard: Option<Bound<T>>,
    /// The child.
    pub node: LNode<T>,
}

/// A top union of the march's distance: the minimum of its children's distances, each divided
/// by its own Lipschitz bound, costly children behind their bounds.
#[derive(Debug, Clone)]
pub struct MarchUnion<T> {
    /// The children in evaluation order.
    pub parts: Vec<MarchPart<T>>,
    /// Scale of the absolute margin.
    pub scale: T,
    /// The relative margin.
    pub rel: T,
    /// Material id before any child is taken.
    pub first_mat: u32,
}

/// The neighbour data of a lowered repetition (read by `union_of_copies` in `src/cpu/repeat.rs` and by `src/codegen/map/repeat.rs`).
#[derive(Debug, Clone, Copy)]
pub struct Near<T> {
    /// Minimum corner of the child's box (child space), capped at [`crate::plan::BIG`].
    pub lo: V3<T>,
    /// Maximum corner of the child's box.
    pub hi: V3<T>,
    /// [`crate::plan::repeat::ring`] per axis.
    pub ring: V3<T>,
}
