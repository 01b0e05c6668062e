//! How far a node's solid reaches from its origin and from each coordinate axis through it: the
//! bounds that rotations, twists, bends and mirrors keep, kept beside the bounding box.
//!
//! A box rotated or twisted becomes the box of its corners' sweep, √2 wider across the axis each
//! time: a chain of twists about one axis doubled the bounds every two levels (40 twists of rate
//! 0.001 about a unit sphere made bounds of ±10⁶ and a Lipschitz bound of 7·10³², and every ray
//! stopped at the camera). A twist keeps each point's distance from its axis and from the origin,
//! and a rotation keeps the distance from the origin (and from its axis when that is a coordinate
//! axis), so these radii stay where the solid is, and the analysis clips each box to them (and
//! reads a box's own radii, `analysis.rs`: this file takes nothing from it).

use glam::DVec3;

use super::Node;

/// The two coordinates across each axis.
pub const ACROSS: [(usize, usize); 3] = [(1, 2), (0, 2), (0, 1)];

/// Upper bounds on the distance of a node's solid from its origin (`ball`) and from the x, y
/// and z axes through it (`axis`); infinite where unbounded.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Radii {
    /// Largest distance from the origin.
    pub ball: f64,
    /// Largest distance from each coordinate axis.
    pub axis: [f64; 3],
}

impl Radii {
    /// The smaller of both, bound by bound.
    pub fn min(self, o: Radii) -> Radii {
        Radii {
            ball: self.ball.min(o.ball),
            axis: [0, 1, 2].map(|i| self.axis[i].min(o.axis[i])),
        }
    }

    /// The larger of both, bound by bound (a union's).
    pub fn max(self, o: Radii) -> Radii {
        Radii {
            ball: self.ball.max(o.ball),
            axis: [0, 1, 2].map(|i| self.axis[i].max(o.axis[i])),
        }
    }

    /// Grown by `r` (a rounding, a shell, a displacement).
    pub fn grown(self, r: f64) -> Radii {
        Radii {
            ball: self.ball + r,
            axis: self.axis.map(|a| a + r),
        }
    }

    /// Moved by `o`: farther by at most its length, or its part across each axis.
    pub fn translated(self, o: DVec3) -> Radii {
        Radii {
            ball: self.ball + o.length(),
            axis: [0, 1, 2].map(|i| {
                let (j, k) = ACROSS[i];
                self.axis[i] + o[j].hypot(o[k])
            }),
        }
    }

    /// The radii of `n` over its children's `kids` (in [`Node::children`] order) and `boxed`,
    /// what its box says of them: the rules that keep a bound where one holds, then the box's.
    pub fn of(n: &Node, kids: &[Radii], boxed: Radii) -> Radii {
        let Some(&first) = kids.first() else {
            return boxed;
        };
        let all = || kids.iter().copied();
        let kept = match n {
            Node::Union(_) => all().fold(first, Radii::max),
            Node::SmoothUnion { .. } => return boxed,
            Node::Intersection(_) | Node::SmoothIntersection { .. } => {
                all().fold(first, Radii::min)
            }
            Node::Subtract { .. } | Node::SmoothSubtract { .. } | Node::Material { .. } => first,
            Node::Translate { offset, .. } => first.translated(*offset),
            Node::Scale { factor, .. } => Radii {
                ball: first.ball * factor,
                axis: first.axis.map(|a| a * factor),
            },
            Node::Rotate { axis, .. } => {
                let a = axis.normalize();
                let mut r = Radii {
                    ball: first.ball,
                    axis: [first.ball; 3],
                };
                // About a coordinate axis, the distance from that axis is kept too.
                for i in 0..3 {
                    if a[i].abs() == 1.0 {
                        r.axis[i] = first.axis[i];
                    }
                }
                r
            }
            // A twist turns the plane across its axis about the axis; a bend turns (x, y) about
            // the z axis; a mirror reflects across a coordinate plane: each keeps |p| and the
            // distances from the axes it leaves unmoved (a mirror: from every axis).
            Node::Twist { axis, .. } => {
                let i = axis.index();
                let mut r = Radii {
                    ball: first.ball,
                    axis: [first.ball; 3],
                };
                r.axis[i] = first.axis[i];
                r
            }
            Node::Bend { .. } => Radii {
                ball: first.ball,
                axis: [first.ball, first.ball, first.axis[2]],
            },
            Node::Mirror { .. } => first,
            Node::Round { radius, .. } => first.grown(*radius),
            Node::Onion { thickness, .. } => first.grown(*thickness),
            Node::Displace { amplitude, .. } => first.grown(amplitude.abs()),
            _ => return boxed,
        };
        kept.min(boxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::builder::{cuboid, sphere};
    use crate::scene::{Axis, Scene};

    #[test]
    fn a_chain_of_twists_or_rotations_keeps_the_bounds_of_what_it_turns() {
        let mut n = sphere(1.0);
        for i in 0..40 {
            n = n.twist(Axis::Y, if i % 2 == 0 { 0.001 } else { -1.0 });
        }
        let a = Scene::new(n).analyse();
        let b = a.root().bounds;
        assert!(b.max.max_element() <= 2f64.sqrt() + 1e-9, "{b:?}");
        assert!(b.min.min_element() >= -(2f64.sqrt()) - 1e-9, "{b:?}");
        let mut r = cuboid([0.5, 1.0, 0.5]);
        for i in 0..199 {
            r = r.rotate([1.0, 2.0, f64::from(i)], 37.0);
        }
        let b = Scene::new(r).analyse().root().bounds;
        let ball = DVec3::new(0.5, 1.0, 0.5).length();
        assert!(b.max.max_element() <= ball + 1e-9, "{b:?}");
        assert!(b.min.min_element() >= -ball - 1e-9, "{b:?}");
    }
}
