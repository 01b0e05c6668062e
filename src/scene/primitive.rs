//! Everything the renderer knows about its primitives but their formulas, in one place: the
//! checks of their parameters, their bounds, their smallest feature size, and
//! [`Prim`], their parameters as the marcher evaluates them — which the one lowering
//! (`plan::lower`) puts on the tree's leaves, the CPU reference evaluates (`src/cpu/sdf.rs`) and
//! the emitter calls as `sd_NAME(p, args…)` of `shaders/lib/sdf_NAME.glsl` ([`Prim::name`],
//! [`Prim::args`]), also from the scene data of a culled union's group.
//!
//! A new primitive is its `Node` variant (`node.rs`, with `any_primitive!`), one arm in each
//! match of this file, and its distance in `src/cpu/sdf.rs` and in `shaders/lib/sdf_NAME.glsl`
//! (docs/architecture.md).

use glam::DVec3;

use super::checks::{bad, finite, finite3, non_negative, nonzero3, positive};
use serde::Serialize;

use super::{Aabb, Node, Result};
use crate::precision::real::Real;
use crate::precision::vec3::V3;

/// A primitive's parameters as the marcher evaluates them, in its precision `T`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[allow(missing_docs)]
pub enum Prim<T> {
    Sphere {
        r: T,
    },
    /// `b` = half − rounding, `r` = rounding.
    Cuboid {
        b: V3<T>,
        r: T,
    },
    /// `n` is the normalised normal.
    Plane {
        n: V3<T>,
        offset: T,
    },
    Torus {
        major: T,
        minor: T,
    },
    Cylinder {
        r: T,
        h: T,
    },
    Capsule {
        r: T,
        h: T,
    },
}

/// One argument of a primitive's distance call, after the point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arg<T> {
    /// A scalar.
    Scalar(T),
    /// A vector.
    Vector(V3<T>),
}

/// A primitive's kind: its position among the [`Prim`] variants (the order groups of a union
/// and the library's files go in) and its name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
pub struct PrimKind {
    /// Position among the variants.
    pub order: u8,
    /// The name: the RON node's in lower case, `sd_NAME` in `shaders/lib/sdf_NAME.glsl`.
    pub name: &'static str,
}

impl PrimKind {
    /// The name of its RON node (`Sphere`, `Box`, …).
    pub fn node_name(self) -> String {
        let mut c = self.name.chars();
        c.next()
            .map(|f| f.to_ascii_uppercase().to_string() + c.as_str())
            .unwrap_or_default()
    }
}

impl<T: Real> Prim<T> {
    /// The primitive of a node in precision `T` (`None` for operators, transforms, warps and
    /// materials).
    pub fn of(n: &Node) -> Option<Self> {
        let t = T::of;
        Some(match n {
            Node::Sphere { radius } => Prim::Sphere { r: t(*radius) },
            Node::Cuboid { half, rounding } => Prim::Cuboid {
                b: V3::of(*half - DVec3::splat(*rounding)),
                r: t(*rounding),
            },
            Node::Plane { normal, offset } => Prim::Plane {
                n: V3::of(normal.normalize()),
                offset: t(*offset),
            },
            Node::Torus { major, minor } => Prim::Torus {
                major: t(*major),
                minor: t(*minor),
            },
            Node::Cylinder {
                radius,
                half_height,
            } => Prim::Cylinder {
                r: t(*radius),
                h: t(*half_height),
            },
            Node::Capsule {
                radius,
                half_height,
            } => Prim::Capsule {
                r: t(*radius),
                h: t(*half_height),
            },
            _ => return None,
        })
    }

    /// Its kind.
    pub fn kind(&self) -> PrimKind {
        let (order, name) = match self {
            Prim::Sphere { .. } => (0, "sphere"),
            Prim::Cuboid { .. } => (1, "box"),
            Prim::Plane { .. } => (2, "plane"),
            Prim::Torus { .. } => (3, "torus"),
            Prim::Cylinder { .. } => (4, "cylinder"),
            Prim::Capsule { .. } => (5, "capsule"),
        };
        PrimKind { order, name }
    }

    /// The arguments of its distance call `sd_NAME(p, args…)`, in order.
    pub fn args(&self) -> Vec<Arg<T>> {
        use Arg::{Scalar as S, Vector as V};
        match *self {
            Prim::Sphere { r } => vec![S(r)],
            Prim::Cuboid { b, r } => vec![V(b), S(r)],
            Prim::Plane { n, offset } => vec![V(n), S(offset)],
            Prim::Torus { major, minor } => vec![S(major), S(minor)],
            Prim::Cylinder { r, h } | Prim::Capsule { r, h } => vec![S(r), S(h)],
        }
    }

    /// Whether culled unions may group it (bounded: all but the plane).
    pub fn groupable(&self) -> bool {
        !matches!(self, Prim::Plane { .. })
    }
}

/// Checks a primitive's parameters (the node at path `p`).
pub(super) fn check(n: &Node, p: &str) -> Result<()> {
    match n {
        Node::Sphere { radius } => {
            positive(p, "radius", *radius)?;
        }
        Node::Cuboid { half, rounding } => {
            finite3(p, "half", *half)?;
            if half.min_element() <= 0.0 {
                return Err(bad(p, "half", "every half extent must be > 0"));
            }
            non_negative(p, "rounding", *rounding)?;
            if *rounding > half.min_element() {
                return Err(bad(
                    p,
                    "rounding",
                    "must not exceed the smallest half extent",
                ));
            }
        }
        Node::Plane { normal, offset } => {
            nonzero3(p, "normal", *normal)?;
            finite(p, "offset", *offset)?;
        }
        Node::Torus { major, minor } => {
            positive(p, "major", *major)?;
            positive(p, "minor", *minor)?;
        }
        Node::Cylinder {
            radius,
            half_height,
        } => {
            positive(p, "radius", *radius)?;
            positive(p, "half_height", *half_height)?;
        }
        Node::Capsule {
            radius,
            half_height,
        } => {
            positive(p, "radius", *radius)?;
            non_negative(p, "half_height", *half_height)?;
        }
        other => unreachable!("not a primitive: {}", other.kind()),
    }
    Ok(())
}

/// The bounds of a primitive (its Lipschitz bound is 1).
pub(super) fn bounds(n: &Node) -> Aabb {
    match n {
        Node::Sphere { radius } => Aabb::centred(DVec3::splat(*radius)),
        Node::Cuboid { half, .. } => Aabb::centred(*half),
        Node::Plane { normal, offset } => plane_bounds(*normal, *offset),
        Node::Torus { major, minor } => {
            let r = major + minor;
            Aabb::centred(DVec3::new(r, *minor, r))
        }
        Node::Cylinder {
            radius,
            half_height,
        } => Aabb::centred(DVec3::new(*radius, *half_height, *radius)),
        Node::Capsule {
            radius,
            half_height,
        } => Aabb::centred(DVec3::new(*radius, half_height + radius, *radius)),
        other => unreachable!("not a primitive: {}", other.kind()),
    }
}

/// Bounds of the half space `dot(p, n) + offset ≤ 0`: finite on one side when n is axis-aligned.
fn plane_bounds(normal: DVec3, offset: f64) -> Aabb {
    let n = normal.normalize();
    let mut b = Aabb::INFINITE;
    for i in 0..3 {
        if (n[i].abs() - 1.0).abs() < 1e-12 {
            if n[i] > 0.0 {
                b.max[i] = -offset;
            } else {
                b.min[i] = offset;
            }
        }
    }
    b
}

/// A primitive's smallest feature: its least radius, half extent or tube radius (`None`: it has
/// none, as a plane).
pub(super) fn smallest_feature(n: &Node) -> Option<f64> {
    match n {
        Node::Sphere { radius } => Some(*radius),
        Node::Cuboid { half, .. } => Some(half.min_element()),
        Node::Plane { .. } => None,
        Node::Torus { minor, .. } => Some(*minor),
        Node::Cylinder {
            radius,
            half_height,
        } => Some(radius.min(*half_height)),
        Node::Capsule { radius, .. } => Some(*radius),
        other => unreachable!("not a primitive: {}", other.kind()),
    }
}

/// One node of every primitive, in [`PrimKind`] order (for the unit tests of the places that
/// follow from this file).
#[cfg(test)]
pub(crate) fn one_of_each() -> Vec<Node> {
    use crate::scene::builder::{capsule, cylinder, plane, rounded_box, sphere, torus};
    vec![
        sphere(1.0),
        rounded_box([1.0, 0.5, 0.25], 0.1),
        plane([0.0, 1.0, 0.0], 1.0),
        torus(1.0, 0.25),
        cylinder(0.5, 1.0),
        capsule(0.25, 0.5),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::{rounded_box, sphere};

    #[test]
    fn a_primitive_is_named_as_its_node_and_only_leaves_are_primitives() {
        let leaves = one_of_each();
        let mut orders = Vec::new();
        for n in &leaves {
            let prim = Prim::<f32>::of(n).expect("a primitive");
            assert_eq!(prim.kind().name, n.kind());
            assert!(n.children().is_empty());
            orders.push(prim.kind().order);
        }
        assert_eq!(orders, (0..leaves.len() as u8).collect::<Vec<_>>());
        assert!(Prim::<f64>::of(&crate::scene::builder::union([sphere(1.0)])).is_none());
    }

    #[test]
    fn a_box_is_lowered_to_its_inner_box_and_rounding() {
        let n = rounded_box([1.0, 0.5, 0.25], 0.125);
        assert_eq!(
            Prim::<f64>::of(&n),
            Some(Prim::Cuboid {
                b: V3::new(0.875, 0.375, 0.125),
                r: 0.125
            })
        );
        assert_eq!(
            Prim::<f64>::of(&n).map(|p| p.kind().node_name()).as_deref(),
            Some("Box")
        );
        assert_eq!(smallest_feature(&n), Some(0.25));
    }
}
