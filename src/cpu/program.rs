//! The scene tree lowered for evaluation: parameters converted to the marcher's precision,
//! materials resolved to ids on the leaves, warp reaches attached, unions planned for culling
//! ([`crate::plan::cull`]). Built once per render.

use std::collections::BTreeMap;

use glam::DVec3;

use super::analytic::CShape;
use super::real::Real;
use super::vec3::V3;
use crate::plan::cull::{self, LowerBound, Part, UnionPlan};
use crate::plan::inverse_rotation_rows;
use crate::plan::march::{Algorithm, MarchPlan, Rest, TopUnion};
use crate::scene::analysis::{bend_stretch, shear_norm};
use crate::scene::{Analysis, Node, Scene};

/// The far-field rescaling of a twist or bend (see [`crate::scene::NodeInfo::reach`]).
#[derive(Debug, Clone, Copy)]
pub struct Reach<T> {
    /// R: the radius up to which the node's Lipschitz bound holds.
    pub radius: T,
    /// The stretch at R: `stretch(|rate| · R)`.
    pub stretch: T,
    /// Minimum corner of the warp's bounds (in its input space), capped at [`crate::plan::BIG`].
    pub lo: V3<T>,
    /// Maximum corner of the warp's bounds.
    pub hi: V3<T>,
}

/// One lowered node. Leaves carry their material id.
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum CNode<T> {
    Sphere {
        r: T,
        mat: u32,
    },
    /// `b` = half − rounding, `r` = rounding.
    Cuboid {
        b: V3<T>,
        r: T,
        mat: u32,
    },
    /// `n` is the normalised normal.
    Plane {
        n: V3<T>,
        offset: T,
        mat: u32,
    },
    Torus {
        major: T,
        minor: T,
        mat: u32,
    },
    Cylinder {
        r: T,
        h: T,
        mat: u32,
    },
    Capsule {
        r: T,
        h: T,
        mat: u32,
    },
    Union(Vec<CNode<T>>),
    /// A union evaluated with culling (same result as `Union`, see [`crate::plan::cull`]).
    CulledUnion(Box<CulledUnion<T>>),
    /// A top union of the march's distance ([`crate::plan::march::TopUnion`]).
    MarchUnion(Box<MarchUnion<T>>),
    Intersection(Vec<CNode<T>>),
    Subtract(Box<CNode<T>>, Box<CNode<T>>),
    SmoothUnion {
        k: T,
        children: Vec<CNode<T>>,
    },
    SmoothIntersection {
        k: T,
        children: Vec<CNode<T>>,
    },
    SmoothSubtract {
        k: T,
        base: Box<CNode<T>>,
        cut: Box<CNode<T>>,
    },
    Translate {
        offset: V3<T>,
        child: Box<CNode<T>>,
    },
    /// Rows of the inverse rotation matrix.
    Rotate {
        rows: [V3<T>; 3],
        child: Box<CNode<T>>,
    },
    Scale {
        s: T,
        inv: T,
        child: Box<CNode<T>>,
    },
    Twist {
        axis: usize,
        plane: (usize, usize),
        rate: T,
        reach: Option<Reach<T>>,
        child: Box<CNode<T>>,
    },
    Bend {
        rate: T,
        reach: Option<Reach<T>>,
        child: Box<CNode<T>>,
    },
    /// Per axis: period (0 = none), 1/period, and for limited repetition (count−1)/2; the
    /// neighbours evaluated besides the own cell's copy ([`super::repeat`]; `None`: none).
    Repeat {
        period: V3<T>,
        inv: V3<T>,
        half: Option<V3<T>>,
        near: Option<Near<T>>,
        child: Box<CNode<T>>,
    },
    Mirror {
        axis: usize,
        child: Box<CNode<T>>,
    },
    Round {
        r: T,
        child: Box<CNode<T>>,
    },
    Onion {
        t: T,
        child: Box<CNode<T>>,
    },
    Displace {
        amp: T,
        freq: T,
        child: Box<CNode<T>>,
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
/// [`crate::plan::BIG`]).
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
    fn of(b: &LowerBound) -> Bound<T> {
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
    pub prim: CNode<T>,
    /// Position of the child in the union (ties go to the smaller).
    pub child: u32,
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

/// One step of a [`CulledUnion`].
#[derive(Debug, Clone)]
#[allow(missing_docs)]
pub enum UnionPart<T> {
    /// A child, skipped when its guard culls it.
    Child {
        child: u32,
        guard: Option<Bound<T>>,
        node: CNode<T>,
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

/// One child of a [`MarchUnion`] ([`crate::plan::march::MarchChild`]).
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
    pub node: CNode<T>,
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

/// What the march of a primary ray evaluates besides the exact intersections.
#[derive(Debug, Clone)]
pub enum CRest<T> {
    /// Nothing.
    Empty,
    /// The whole field times `1 / L`.
    Field(T),
    /// The tree with [`CNode::MarchUnion`]s at its top.
    Tree(CNode<T>),
}

/// The scene-aware plan of primary rays ([`crate::plan::march::MarchPlan`]) lowered.
#[derive(Debug, Clone)]
pub struct MarchProgram<T> {
    /// Exact intersections with their material ids.
    pub analytic: Vec<(CShape<T>, u32)>,
    /// What is marched.
    pub rest: CRest<T>,
    /// The rest's box, capped at [`crate::plan::BIG`].
    pub bounds: Option<(V3<T>, V3<T>)>,
    /// The largest Lipschitz bound of the rest.
    pub lipschitz: T,
}

/// The lowered scene tree.
#[derive(Debug, Clone)]
pub struct Program<T> {
    /// Root node.
    pub root: CNode<T>,
    /// The tree without the warps' far fields: the scene model's field, which ambient
    /// occlusion reads (`None`: the same as `root`).
    pub model: Option<CNode<T>>,
    /// The box primary rays must touch to be marched ([`cull::ray_bounds`]), capped at
    /// [`crate::plan::BIG`].
    pub ray_bounds: Option<(V3<T>, V3<T>)>,
    /// The scene-aware plan of primary rays; `None`: they are marched naively.
    pub march: Option<MarchProgram<T>>,
}

impl<T: Real> Program<T> {
    /// Lowers a scene with its analysis (culled unions when `scene.settings.culling`), primary
    /// rays planned by [`Algorithm::SceneAware`].
    pub fn new(scene: &Scene, analysis: &Analysis) -> Self {
        Self::with_algorithm(scene, analysis, Algorithm::SceneAware)
    }

    /// [`Program::new`] with primary rays traced by `algorithm`.
    pub fn with_algorithm(scene: &Scene, analysis: &Analysis, algorithm: Algorithm) -> Self {
        let mut index = 0;
        let bounds = if scene.settings.culling {
            Some(cull::lower_bounds(&scene.root, analysis))
        } else {
            None
        };
        let mut ctx = Lowering {
            analysis,
            bounds: bounds.as_deref(),
            top: None,
            far_fields: true,
        };
        let root = lower(&scene.root, &mut ctx, &mut index);
        // The model's field for shading, where a warp has a far field to leave out.
        let model = analysis.nodes.iter().any(|n| n.reach.is_some()).then(|| {
            ctx.far_fields = false;
            lower(&scene.root, &mut ctx, &mut 0)
        });
        let march = MarchPlan::new(scene, analysis, algorithm).map(|plan| {
            let rest = match &plan.rest {
                Rest::Empty => CRest::Empty,
                Rest::Field { inv_lipschitz } => CRest::Field(T::of(*inv_lipschitz)),
                Rest::Unions(unions) => {
                    let mut index = 0;
                    let mut top = Lowering {
                        analysis,
                        bounds: bounds.as_deref(),
                        top: Some(unions),
                        far_fields: true,
                    };
                    CRest::Tree(lower(&scene.root, &mut top, &mut index))
                }
            };
            MarchProgram {
                analytic: plan
                    .analytic
                    .iter()
                    .map(|a| (CShape::of(&a.shape), a.material))
                    .collect(),
                rest,
                bounds: plan
                    .rest_bounds
                    .map(|b| (V3::of(cull::capped(b.min)), V3::of(cull::capped(b.max)))),
                lipschitz: T::of(plan.rest_lipschitz),
            }
        });
        Program {
            root,
            model,
            ray_bounds: bounds
                .as_deref()
                .and_then(|b| cull::ray_bounds(scene, b))
                .map(|b| (V3::of(cull::capped(b.min)), V3::of(cull::capped(b.max)))),
            march,
        }
    }

    /// How far the ray `ro + t·rd` is marched: `None` when its segment `[0, far]` misses the
    /// ray bounds grown by `reach` (the largest distance at which the marcher reports a hit:
    /// `epsilon(far) · L`), so it cannot hit anything and is not marched; else the smaller of
    /// `far` and where it leaves them, beyond which it cannot hit anything either
    /// ([`super::slab::ray_box_exit`]; the box and the far end are widened by 0.1 % of `reach`
    /// and `far`, and the box by [`cull::ray_bounds`]'s margin, against rounding).
    pub fn ray_limit(&self, ro: V3<T>, rd: V3<T>, far: T, reach: T) -> Option<T> {
        let widen = T::of(1.001);
        match &self.ray_bounds {
            None => Some(far),
            Some((lo, hi)) => {
                super::slab::ray_box_exit(ro, rd, *lo, *hi, far * widen, reach * widen)
                    .map(|exit| exit.min(far))
            }
        }
    }
}

struct Lowering<'a> {
    analysis: &'a Analysis,
    bounds: Option<&'a [Option<LowerBound>]>,
    /// The top unions of the march's distance, when lowering it.
    top: Option<&'a BTreeMap<usize, TopUnion>>,
    /// Whether warps get their far fields (not in [`Program::model`]).
    far_fields: bool,
}

/// A top union of the march lowered ([`MarchUnion`]); leaves `index` after the union's subtree.
fn march_union<T: Real>(
    n: &Node,
    children: &[Node],
    plan: &TopUnion,
    ctx: &mut Lowering,
    me: usize,
    index: &mut usize,
) -> CNode<T> {
    let parts = plan
        .children
        .iter()
        .map(|c| {
            *index = c.node;
            MarchPart {
                order: c.node as u32,
                inv_lipschitz: T::of(c.inv_lipschitz),
                lipschitz: T::of(c.lipschitz),
                guard: c.guard.as_ref().map(Bound::of),
                node: lower(&children[c.position], ctx, index),
            }
        })
        .collect();
    *index = me + n.node_count();
    CNode::MarchUnion(Box::new(MarchUnion {
        parts,
        scale: T::of(plan.scale),
        rel: T::epsilon() * T::of(cull::MARGIN_ULPS),
        first_mat: plan.first_mat,
    }))
}

fn boxed<T: Real>(n: &Node, a: &mut Lowering, i: &mut usize) -> Box<CNode<T>> {
    Box::new(lower(n, a, i))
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

/// A union lowered with its culling plan.
fn culled_union<T: Real>(children: Vec<CNode<T>>, plan: UnionPlan, first_mat: u32) -> CNode<T> {
    let mut slots: Vec<Option<CNode<T>>> = children.into_iter().map(Some).collect();
    let mut take = |c: usize| slots[c].take().expect("a plan uses each child once");
    let parts = plan
        .parts
        .into_iter()
        .map(|part| match part {
            Part::Child { child, guard, .. } => UnionPart::Child {
                child: child as u32,
                guard: guard.as_ref().map(Bound::of),
                node: take(child),
            },
            Part::Group(g) => UnionPart::Group(Group {
                nodes: g
                    .nodes
                    .iter()
                    .map(|n| GroupNode {
                        lo: V3::of(cull::capped(n.aabb.min)),
                        hi: V3::of(cull::capped(n.aabb.max)),
                        skip: n.skip,
                        start: n.start,
                        end: n.end,
                    })
                    .collect(),
                items: g
                    .items
                    .iter()
                    .map(|item| {
                        let lowered = take(item.child);
                        let prim = match lowered {
                            CNode::Translate { child, .. } if item.single.translated => *child,
                            other => other,
                        };
                        Item {
                            offset: V3::of(item.single.offset),
                            prim,
                            child: item.child as u32,
                        }
                    })
                    .collect(),
                grid: g.grid.map(Grid::of),
            }),
        })
        .collect();
    CNode::CulledUnion(Box::new(CulledUnion {
        parts,
        scale: T::of(plan.scale),
        rel: T::epsilon() * T::of(cull::MARGIN_ULPS),
        first_mat,
    }))
}

fn lower<T: Real>(n: &Node, ctx: &mut Lowering, index: &mut usize) -> CNode<T> {
    let a = ctx.analysis;
    let me = *index;
    let info = &a.nodes[*index];
    *index += 1;
    let mat = info.material;
    let reach = info.reach.filter(|_| ctx.far_fields);
    let t = T::of;
    match n {
        Node::Sphere { .. }
        | Node::Cuboid { .. }
        | Node::Plane { .. }
        | Node::Torus { .. }
        | Node::Cylinder { .. }
        | Node::Capsule { .. } => lower_primitive(n, mat),
        Node::Union(c) => lower_union(n, c, ctx, me, index),
        Node::Intersection(c) => {
            CNode::Intersection(c.iter().map(|c| lower(c, ctx, index)).collect())
        }
        Node::Subtract { base, cut } => {
            let b = boxed(base, ctx, index);
            CNode::Subtract(b, boxed(cut, ctx, index))
        }
        Node::SmoothUnion { k, children } => CNode::SmoothUnion {
            k: t(*k),
            children: children.iter().map(|c| lower(c, ctx, index)).collect(),
        },
        Node::SmoothIntersection { k, children } => CNode::SmoothIntersection {
            k: t(*k),
            children: children.iter().map(|c| lower(c, ctx, index)).collect(),
        },
        Node::SmoothSubtract { k, base, cut } => {
            let b = boxed(base, ctx, index);
            CNode::SmoothSubtract {
                k: t(*k),
                base: b,
                cut: boxed(cut, ctx, index),
            }
        }
        Node::Translate { offset, child } => CNode::Translate {
            offset: V3::of(*offset),
            child: boxed(child, ctx, index),
        },
        Node::Rotate {
            axis,
            degrees,
            child,
        } => CNode::Rotate {
            rows: inverse_rotation_rows(*axis, *degrees).map(V3::of),
            child: boxed(child, ctx, index),
        },
        Node::Scale { factor, child } => CNode::Scale {
            s: t(*factor),
            inv: t(1.0 / factor),
            child: boxed(child, ctx, index),
        },
        Node::Twist { axis, rate, child } => CNode::Twist {
            axis: axis.index(),
            plane: axis.plane(),
            rate: t(*rate),
            reach: reach.map(|r| Reach {
                radius: t(r),
                stretch: t(shear_norm(rate.abs() * r)),
                lo: V3::of(cull::capped(info.bounds.min)),
                hi: V3::of(cull::capped(info.bounds.max)),
            }),
            child: boxed(child, ctx, index),
        },
        Node::Bend { rate, child } => CNode::Bend {
            rate: t(*rate),
            reach: reach.map(|r| Reach {
                radius: t(r),
                stretch: t(bend_stretch(rate.abs() * r)),
                lo: V3::of(cull::capped(info.bounds.min)),
                hi: V3::of(cull::capped(info.bounds.max)),
            }),
            child: boxed(child, ctx, index),
        },
        Node::Repeat {
            period,
            count,
            child,
        } => lower_repeat(a, me, *period, *count, boxed(child, ctx, index)),
        Node::Mirror { axis, child } => CNode::Mirror {
            axis: axis.index(),
            child: boxed(child, ctx, index),
        },
        Node::Round { radius, child } => CNode::Round {
            r: t(*radius),
            child: boxed(child, ctx, index),
        },
        Node::Onion { thickness, child } => CNode::Onion {
            t: t(*thickness),
            child: boxed(child, ctx, index),
        },
        Node::Displace {
            amplitude,
            frequency,
            child,
        } => CNode::Displace {
            amp: t(*amplitude),
            freq: t(*frequency),
            child: boxed(child, ctx, index),
        },
        // Materials are resolved to ids on the leaves; the node itself evaluates its child.
        Node::Material { child, .. } => lower(child, ctx, index),
    }
}

/// A union lowered: a top union of the march ([`MarchUnion`]), a culled union, or a plain one.
fn lower_union<T: Real>(
    n: &Node,
    c: &[Node],
    ctx: &mut Lowering,
    me: usize,
    index: &mut usize,
) -> CNode<T> {
    if let Some(plan) = ctx.top.and_then(|t| t.get(&me)) {
        return march_union(n, c, plan, ctx, me, index);
    }
    let a = ctx.analysis;
    let children: Vec<CNode<T>> = c.iter().map(|c| lower(c, ctx, index)).collect();
    let plan = ctx.bounds.and_then(|b| cull::plan_union(c, me, b));
    match plan {
        None => CNode::Union(children),
        Some(plan) => {
            let first_mat = a.nodes[cull::first_leaf(n, me)].material;
            culled_union(children, plan, first_mat)
        }
    }
}

/// A primitive leaf with its material id.
fn lower_primitive<T: Real>(n: &Node, mat: u32) -> CNode<T> {
    let t = T::of;
    match n {
        Node::Sphere { radius } => CNode::Sphere { r: t(*radius), mat },
        Node::Cuboid { half, rounding } => CNode::Cuboid {
            b: V3::of(*half - DVec3::splat(*rounding)),
            r: t(*rounding),
            mat,
        },
        Node::Plane { normal, offset } => CNode::Plane {
            n: V3::of(normal.normalize()),
            offset: t(*offset),
            mat,
        },
        Node::Torus { major, minor } => CNode::Torus {
            major: t(*major),
            minor: t(*minor),
            mat,
        },
        Node::Cylinder {
            radius,
            half_height,
        } => CNode::Cylinder {
            r: t(*radius),
            h: t(*half_height),
            mat,
        },
        Node::Capsule {
            radius,
            half_height,
        } => CNode::Capsule {
            r: t(*radius),
            h: t(*half_height),
            mat,
        },
        other => unreachable!("not a primitive: {}", other.kind()),
    }
}

/// The inverse periods of a repetition (0 where an axis does not repeat).
/// A repetition lowered with the neighbours it checks ([`super::repeat`]): the child's box and
/// [`crate::plan::repeat::ring`] per axis (axes whose period rounds to 0 in T are not repeated
/// in T).
fn lower_repeat<T: Real>(
    a: &Analysis,
    me: usize,
    period: DVec3,
    count: Option<[u32; 3]>,
    child: Box<CNode<T>>,
) -> CNode<T> {
    let child_bounds = a.nodes[me + 1].bounds;
    let n = crate::plan::repeat::ring(period, &child_bounds, a.nodes[me].value_window.1);
    let ring = DVec3::from_array([0, 1, 2].map(|i| {
        if T::of(period[i]) > T::zero() {
            f64::from(n[i])
        } else {
            0.0
        }
    }));
    CNode::Repeat {
        period: V3::of(period),
        inv: V3::of(repeat_inverse(period)),
        half: count.map(repeat_half),
        near: (ring.max_element() > 0.0).then(|| Near {
            lo: V3::of(cull::capped(child_bounds.min)),
            hi: V3::of(cull::capped(child_bounds.max)),
            ring: V3::of(ring),
        }),
        child,
    }
}

fn repeat_inverse(period: DVec3) -> DVec3 {
    DVec3::new(
        if period.x > 0.0 { 1.0 / period.x } else { 0.0 },
        if period.y > 0.0 { 1.0 / period.y } else { 0.0 },
        if period.z > 0.0 { 1.0 / period.z } else { 0.0 },
    )
}

/// The half-extents (in cells) of a limited repetition of `count` copies per axis.
fn repeat_half<T: Real>(count: [u32; 3]) -> V3<T> {
    V3::of(DVec3::new(
        f64::from(count[0] - 1) * 0.5,
        f64::from(count[1] - 1) * 0.5,
        f64::from(count[2] - 1) * 0.5,
    ))
}

/// The neighbour data of a lowered repetition (read by [`super::repeat::union_of_copies`]).
#[derive(Debug, Clone, Copy)]
pub struct Near<T> {
    /// Minimum corner of the child's box (child space), capped at [`crate::plan::BIG`].
    pub lo: V3<T>,
    /// Maximum corner of the child's box.
    pub hi: V3<T>,
    /// [`crate::plan::repeat::ring`] per axis.
    pub ring: V3<T>,
}
