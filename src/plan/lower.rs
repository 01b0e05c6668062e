//! The one lowering of the scene tree into [`super::tree`], shared by the CPU reference and the
//! GLSL emitter: parameters converted to the marcher's precision (a primitive's by
//! [`crate::scene::Prim::of`]), materials resolved to ids on
//! the leaves, warp reaches attached, repetitions given the neighbours they check, unions planned
//! for culling ([`super::cull`]) or as the march's top unions ([`super::march`]).

use std::collections::BTreeMap;

use glam::DVec3;

use super::cull::{self, LowerBound, Part, UnionPlan};
use super::inverse_rotation_rows;
use super::march::TopUnion;
use super::tree::{
    Bound, CulledUnion, Grid, Group, GroupNode, Item, LNode, MarchPart, MarchUnion, Near, Op,
    Reach, UnionPart,
};
use crate::precision::Precision;
use crate::precision::real::Real;
use crate::precision::vec3::V3;
use crate::scene::analysis::{bend_stretch, shear_norm};
use crate::scene::{Analysis, Node, Prim};

/// How a tree is lowered.
#[derive(Debug, Clone, Copy)]
pub struct Lowering<'a> {
    /// The scene's analysis.
    pub analysis: &'a Analysis,
    /// The lower bounds of every node ([`cull::lower_bounds`]) when unions are culled.
    pub bounds: Option<&'a [Option<LowerBound>]>,
    /// The top unions of the march's distance (by pre-order index), when lowering it.
    pub top: Option<&'a BTreeMap<usize, TopUnion>>,
    /// Whether warps get their far fields (not in the model's field that shading reads).
    pub far_fields: bool,
    /// The precision the tree is evaluated in (a `T` of `f64` may stand for an `f32` kernel:
    /// what depends on the precision is decided in this one).
    pub precision: Precision,
}

impl Lowering<'_> {
    /// The tree of `root` (the scene's root, which `analysis` is of), in `T`.
    pub fn lower<T: Real>(&self, root: &Node) -> LNode<T> {
        lower(root, self, &mut 0)
    }
}

fn node<T>(at: usize, op: Op<T>) -> LNode<T> {
    LNode { at: at as u32, op }
}

fn boxed<T: Real>(n: &Node, ctx: &Lowering, i: &mut usize) -> Box<LNode<T>> {
    Box::new(lower(n, ctx, i))
}

fn list<T: Real>(c: &[Node], ctx: &Lowering, i: &mut usize) -> Vec<LNode<T>> {
    c.iter().map(|c| lower(c, ctx, i)).collect()
}

/// The relative term of the culling margin in the lowering's precision.
fn margin_rel<T: Real>(ctx: &Lowering) -> T {
    T::of(cull::margin_rel(ctx.precision == Precision::F64))
}

fn lower<T: Real>(n: &Node, ctx: &Lowering, index: &mut usize) -> LNode<T> {
    let me = *index;
    *index += 1;
    let t = T::of;
    let op = match n {
        crate::scene::any_primitive!() => Op::Prim {
            prim: Prim::of(n).expect("a primitive"),
            mat: ctx.analysis.nodes[me].material,
        },
        Node::Union(c) => return lower_union(n, c, ctx, me, index),
        Node::Intersection(c) => Op::Intersection(list(c, ctx, index)),
        Node::Subtract { base, cut } => {
            let b = boxed(base, ctx, index);
            Op::Subtract(b, boxed(cut, ctx, index))
        }
        Node::SmoothUnion { k, children } => Op::SmoothUnion {
            k: t(*k),
            children: list(children, ctx, index),
        },
        Node::SmoothIntersection { k, children } => Op::SmoothIntersection {
            k: t(*k),
            children: list(children, ctx, index),
        },
        Node::SmoothSubtract { k, base, cut } => {
            let b = boxed(base, ctx, index);
            Op::SmoothSubtract {
                k: t(*k),
                base: b,
                cut: boxed(cut, ctx, index),
            }
        }
        Node::Twist { .. } | Node::Bend { .. } => lower_warp(n, ctx, me, index),
        Node::Repeat {
            period,
            count,
            child,
        } => lower_repeat(ctx, me, *period, *count, boxed(child, ctx, index)),
        // Materials are resolved to ids on the leaves; the node itself evaluates its child.
        Node::Material { child, .. } => return lower(child, ctx, index),
        _ => lower_unary(n, ctx, index),
    };
    node(me, op)
}

/// The transforms and the unary operators on distances.
fn lower_unary<T: Real>(n: &Node, ctx: &Lowering, index: &mut usize) -> Op<T> {
    let t = T::of;
    match n {
        Node::Translate { offset, child } => Op::Translate {
            offset: V3::of(*offset),
            child: boxed(child, ctx, index),
        },
        Node::Rotate {
            axis,
            degrees,
            child,
        } => Op::Rotate {
            rows: inverse_rotation_rows(*axis, *degrees).map(V3::of),
            child: boxed(child, ctx, index),
        },
        Node::Scale { factor, child } => Op::Scale {
            s: t(*factor),
            inv: t(1.0 / factor),
            child: boxed(child, ctx, index),
        },
        Node::Mirror { axis, child } => Op::Mirror {
            axis: axis.index(),
            child: boxed(child, ctx, index),
        },
        Node::Round { radius, child } => Op::Round {
            r: t(*radius),
            child: boxed(child, ctx, index),
        },
        Node::Onion { thickness, child } => Op::Onion {
            t: t(*thickness),
            child: boxed(child, ctx, index),
        },
        Node::Displace {
            amplitude,
            frequency,
            child,
        } => Op::Displace {
            amp: t(*amplitude),
            freq: t(*frequency),
            child: boxed(child, ctx, index),
        },
        other => unreachable!("not a transform or unary operator: {}", other.kind()),
    }
}

/// A twist or a bend, with its far field's reach (when the lowering keeps far fields).
fn lower_warp<T: Real>(n: &Node, ctx: &Lowering, me: usize, index: &mut usize) -> Op<T> {
    let info = &ctx.analysis.nodes[me];
    let reach = info.reach.filter(|_| ctx.far_fields);
    let t = T::of;
    let reach_of = |r: f64, stretch: f64| Reach {
        radius: t(r),
        stretch: t(stretch),
        lo: V3::of(cull::capped(info.bounds.min)),
        hi: V3::of(cull::capped(info.bounds.max)),
    };
    match n {
        Node::Twist { axis, rate, child } => Op::Twist {
            axis: axis.index(),
            plane: axis.plane(),
            rate: t(*rate),
            reach: reach.map(|r| reach_of(r, shear_norm(rate.abs() * r))),
            child: boxed(child, ctx, index),
        },
        Node::Bend { rate, child } => Op::Bend {
            rate: t(*rate),
            reach: reach.map(|r| reach_of(r, bend_stretch(rate.abs() * r))),
            child: boxed(child, ctx, index),
        },
        other => unreachable!("not a twist or bend: {}", other.kind()),
    }
}

/// A union lowered: a top union of the march ([`MarchUnion`]), a culled union, or a plain one.
fn lower_union<T: Real>(
    n: &Node,
    c: &[Node],
    ctx: &Lowering,
    me: usize,
    index: &mut usize,
) -> LNode<T> {
    if let Some(plan) = ctx.top.and_then(|t| t.get(&me)) {
        return node(me, march_union(n, c, plan, ctx, me, index));
    }
    let children = list(c, ctx, index);
    let plan = ctx.bounds.and_then(|b| cull::plan_union(c, me, b));
    let op = match plan {
        None => Op::Union(children),
        Some(plan) => {
            let first_mat = ctx.analysis.nodes[cull::first_leaf(n, me)].material;
            culled_union(children, plan, first_mat, margin_rel(ctx))
        }
    };
    node(me, op)
}

/// A top union of the march lowered ([`MarchUnion`]); leaves `index` after the union's subtree.
fn march_union<T: Real>(
    n: &Node,
    children: &[Node],
    plan: &TopUnion,
    ctx: &Lowering,
    me: usize,
    index: &mut usize,
) -> Op<T> {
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
    Op::MarchUnion(Box::new(MarchUnion {
        parts,
        scale: T::of(plan.scale),
        rel: margin_rel(ctx),
        first_mat: plan.first_mat,
    }))
}

/// A union lowered with its culling plan.
fn culled_union<T: Real>(
    children: Vec<LNode<T>>,
    plan: UnionPlan,
    first_mat: u32,
    rel: T,
) -> Op<T> {
    let mut slots: Vec<Option<LNode<T>>> = children.into_iter().map(Some).collect();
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
                kind: g.kind,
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
                        let (prim, translate) = match lowered {
                            LNode {
                                at,
                                op: Op::Translate { child, .. },
                            } if item.single.translated => (*child, Some(at)),
                            other => (other, None),
                        };
                        Item {
                            offset: V3::of(item.single.offset),
                            prim,
                            child: item.child as u32,
                            translate,
                        }
                    })
                    .collect(),
                grid: g.grid.map(Grid::of),
            }),
        })
        .collect();
    Op::CulledUnion(Box::new(CulledUnion {
        parts,
        scale: T::of(plan.scale),
        rel,
        first_mat,
    }))
}

/// A repetition lowered with the neighbours it checks (`src/cpu/repeat.rs`): the child's box and
/// [`super::repeat::ring`] per axis (axes whose period rounds to 0 in the lowering's precision
/// are not repeated).
fn lower_repeat<T: Real>(
    ctx: &Lowering,
    me: usize,
    period: DVec3,
    count: Option<[u32; 3]>,
    child: Box<LNode<T>>,
) -> Op<T> {
    let a = ctx.analysis;
    let child_bounds = a.nodes[me + 1].bounds;
    let n = super::repeat::ring(period, &child_bounds, a.nodes[me].value_window.1);
    let ring = DVec3::from_array([0, 1, 2].map(|i| {
        if ctx.precision.round(period[i]) > 0.0 {
            f64::from(n[i])
        } else {
            0.0
        }
    }));
    Op::Repeat {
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

/// The inverse periods of a repetition (0 where an axis does not repeat).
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
