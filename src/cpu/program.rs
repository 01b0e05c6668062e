//! The scene tree lowered for evaluation: parameters converted to the marcher's precision,
//! materials resolved to ids on the leaves, warp reaches attached. Built once per render.

use glam::{DQuat, DVec3};

use super::real::Real;
use super::vec3::V3;
use crate::scene::analysis::{bend_stretch, shear_norm};
use crate::scene::{Analysis, Node, Scene};

/// Coordinates beyond this are treated as infinite (GLSL has no infinity literal; the generated
/// kernel uses the same cap).
pub const BIG: f64 = 1e30;

/// The far-field rescaling of a twist or bend (see [`crate::scene::NodeInfo::reach`]).
#[derive(Debug, Clone, Copy)]
pub struct Reach<T> {
    /// R: the radius up to which the node's Lipschitz bound holds.
    pub radius: T,
    /// The stretch at R: `stretch(|rate| · R)`.
    pub stretch: T,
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
    /// Per axis: period (0 = none), 1/period, and for limited repetition (count−1)/2.
    Repeat {
        period: V3<T>,
        inv: V3<T>,
        half: Option<V3<T>>,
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

/// The lowered scene tree.
#[derive(Debug, Clone)]
pub struct Program<T> {
    /// Root node.
    pub root: CNode<T>,
}

impl<T: Real> Program<T> {
    /// Lowers a scene with its analysis.
    pub fn new(scene: &Scene, analysis: &Analysis) -> Self {
        let mut index = 0;
        Program {
            root: lower(&scene.root, analysis, &mut index),
        }
    }
}

/// The inverse rotation of an axis–angle, as matrix rows (shared with codegen).
pub fn inverse_rotation_rows(axis: DVec3, degrees: f64) -> [DVec3; 3] {
    let q = DQuat::from_axis_angle(axis.normalize(), degrees.to_radians()).inverse();
    let m = glam::DMat3::from_quat(q).transpose();
    [m.x_axis, m.y_axis, m.z_axis]
}

fn boxed<T: Real>(n: &Node, a: &Analysis, i: &mut usize) -> Box<CNode<T>> {
    Box::new(lower(n, a, i))
}

fn lower<T: Real>(n: &Node, a: &Analysis, index: &mut usize) -> CNode<T> {
    let info = &a.nodes[*index];
    *index += 1;
    let mat = info.material;
    let reach = info.reach;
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
        Node::Union(c) => CNode::Union(c.iter().map(|c| lower(c, a, index)).collect()),
        Node::Intersection(c) => {
            CNode::Intersection(c.iter().map(|c| lower(c, a, index)).collect())
        }
        Node::Subtract { base, cut } => {
            let b = boxed(base, a, index);
            CNode::Subtract(b, boxed(cut, a, index))
        }
        Node::SmoothUnion { k, children } => CNode::SmoothUnion {
            k: t(*k),
            children: children.iter().map(|c| lower(c, a, index)).collect(),
        },
        Node::SmoothIntersection { k, children } => CNode::SmoothIntersection {
            k: t(*k),
            children: children.iter().map(|c| lower(c, a, index)).collect(),
        },
        Node::SmoothSubtract { k, base, cut } => {
            let b = boxed(base, a, index);
            CNode::SmoothSubtract {
                k: t(*k),
                base: b,
                cut: boxed(cut, a, index),
            }
        }
        Node::Translate { offset, child } => CNode::Translate {
            offset: V3::of(*offset),
            child: boxed(child, a, index),
        },
        Node::Rotate {
            axis,
            degrees,
            child,
        } => CNode::Rotate {
            rows: inverse_rotation_rows(*axis, *degrees).map(V3::of),
            child: boxed(child, a, index),
        },
        Node::Scale { factor, child } => CNode::Scale {
            s: t(*factor),
            inv: t(1.0 / factor),
            child: boxed(child, a, index),
        },
        Node::Twist { axis, rate, child } => CNode::Twist {
            axis: axis.index(),
            plane: axis.plane(),
            rate: t(*rate),
            reach: reach.map(|r| Reach {
                radius: t(r),
                stretch: t(shear_norm(rate.abs() * r)),
            }),
            child: boxed(child, a, index),
        },
        Node::Bend { rate, child } => CNode::Bend {
            rate: t(*rate),
            reach: reach.map(|r| Reach {
                radius: t(r),
                stretch: t(bend_stretch(rate.abs() * r)),
            }),
            child: boxed(child, a, index),
        },
        Node::Repeat {
            period,
            count,
            child,
        } => {
            let inv = DVec3::new(
                if period.x > 0.0 { 1.0 / period.x } else { 0.0 },
                if period.y > 0.0 { 1.0 / period.y } else { 0.0 },
                if period.z > 0.0 { 1.0 / period.z } else { 0.0 },
            );
            CNode::Repeat {
                period: V3::of(*period),
                inv: V3::of(inv),
                half: count.map(|c| {
                    V3::of(DVec3::new(
                        f64::from(c[0] - 1) * 0.5,
                        f64::from(c[1] - 1) * 0.5,
                        f64::from(c[2] - 1) * 0.5,
                    ))
                }),
                child: boxed(child, a, index),
            }
        }
        Node::Mirror { axis, child } => CNode::Mirror {
            axis: axis.index(),
            child: boxed(child, a, index),
        },
        Node::Round { radius, child } => CNode::Round {
            r: t(*radius),
            child: boxed(child, a, index),
        },
        Node::Onion { thickness, child } => CNode::Onion {
            t: t(*thickness),
            child: boxed(child, a, index),
        },
        Node::Displace {
            amplitude,
            frequency,
            child,
        } => CNode::Displace {
            amp: t(*amplitude),
            freq: t(*frequency),
            child: boxed(child, a, index),
        },
        // Materials are resolved to ids on the leaves; the node itself evaluates its child.
        Node::Material { child, .. } => lower(child, a, index),
    }
}
