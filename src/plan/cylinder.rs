//! The round bound of a twisted or bent rest: where what the march evaluates is one twist or
//! bend (through one-child unions, materials, translations, rotations and uniform scales that
//! keep its axis parallel to a coordinate axis, and roundings by 0), its surface lies
//! in a cylinder about the warp's axis, and primary rays are marched only where they are inside
//! both that cylinder and the rest's box ([`super::march::MarchPlan::rest_cylinder`]).
//!
//! A twist about an axis rotates the plane across it by an angle that depends on the point, and
//! a bend rotates the (x, y) plane about z: rotations in that plane, which keep every point's
//! distance from the axis and its coordinate along it. A point is on the warped surface exactly
//! when its rotated image is on the child's surface, so its distance from the axis is at most
//! the child's box's radial extent ([`Aabb::radial_extent`], the largest distance of the box's
//! points from the axis). The analysis bounds the warp by that extent's square about the axis
//! ([`Aabb::swept`]); the circle inside it leaves out the square's corners, a fifth of its area,
//! where a ray near the twisted seed column took its march's first steps for nothing.

use glam::{DMat3, DVec3};

use crate::scene::{Aabb, Analysis, Axis, Node};

/// Below this `sin²` of the angle between a ray and a cylinder's axis, the clip leaves the
/// ray's span as the box made it (`slab::ray_cylinder_clip` in `src/cpu`, `ray_cylinder_clip`
/// in `shaders/lib/ray_cylinder.glsl`): the ray's closest approach to the axis, where the clip is
/// measured from, then stays within `10³ · |eye − axis|` of the eye, where the rounding of the
/// clip's ends is orders of magnitude below the cylinder's growth.
pub const MIN_SIN2: f64 = 1e-6;

/// A cylinder about a line parallel to a coordinate axis, unbounded along it (the rest's box
/// bounds it there).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Cylinder {
    /// The two coordinate axes across the cylinder's axis.
    pub plane: (usize, usize),
    /// Where the axis crosses the plane: its coordinates along `plane.0` and `plane.1`.
    pub centre: (f64, f64),
    /// The radius, grown against rounding as the rest's box is.
    pub radius: f64,
}

impl Cylinder {
    /// The cylinder holding the surface of `rest` (the tree without its exact children, in
    /// world space), whose analysis is `analysis`, grown by `grow`: `None` unless `rest` is one
    /// twist or bend under one-child unions, materials, translations, rotations, uniform scales
    /// and roundings by 0 that leave its axis parallel to a coordinate axis (exactly: a rotation
    /// by 0° is the identity, one by 360° is not), with a finite radial extent below
    /// [`crate::plan::BIG`].
    pub(super) fn of_rest(rest: &Node, analysis: &Analysis, grow: f64) -> Option<Cylinder> {
        // The warp's space to the world's: p_world = m · p_warp + c, a rotation times a scale.
        let mut m = DMat3::IDENTITY;
        let mut c = DVec3::ZERO;
        let mut node = rest;
        let mut index = 0;
        let axis = loop {
            match node {
                Node::Union(children) if children.len() == 1 => node = &children[0],
                Node::Material { child, .. } => node = child,
                Node::Round { radius, child } if *radius == 0.0 => node = child,
                Node::Translate { offset, child } => {
                    c += m * *offset;
                    node = child;
                }
                Node::Rotate {
                    axis,
                    degrees,
                    child,
                } => {
                    // The rows of the inverse are the rotation's columns.
                    let [x, y, z] = super::inverse_rotation_rows(*axis, *degrees);
                    m *= DMat3::from_cols(x, y, z);
                    node = child;
                }
                Node::Scale { factor, child } => {
                    m *= *factor;
                    node = child;
                }
                Node::Twist { axis, .. } => break *axis,
                Node::Bend { .. } => break Axis::Z,
                _ => return None,
            }
            // A node's only child follows it in pre-order.
            index += 1;
        };
        let child: Aabb = analysis.nodes.get(index + 1)?.bounds;
        // The warp's axis in the world: parallel to a coordinate axis, or no cylinder. A
        // quarter turn leaves ~1e-16 of the other axes (cos 90° in f64): an axis tilted by
        // 1e-12 moves the cylinder by 1e-12 of the box's extent, far below the growth.
        let d = m.col(axis.index());
        let k = (0..3).max_by(|&i, &j| d[i].abs().total_cmp(&d[j].abs()))?;
        let tilted = |j: usize| j != k && (d[j].abs() > 1e-12 * d[k].abs() || d[j].is_nan());
        if d[k].abs() == 0.0 || d[k].is_nan() || (0..3).any(tilted) {
            return None;
        }
        let plane = Axis::ALL[k].plane();
        let radius = child.radial_extent(axis.plane()) * d[k].abs() + grow;
        let centre = (c[plane.0], c[plane.1]);
        let finite = |v: f64| v.is_finite() && v.abs() < crate::plan::BIG;
        (finite(radius) && finite(centre.0) && finite(centre.1)).then_some(Cylinder {
            plane,
            centre,
            radius,
        })
    }

    /// The cylinder's distance from a point's projection on the plane to the axis, squared.
    pub fn radial2(&self, p: DVec3) -> f64 {
        let a = p[self.plane.0] - self.centre.0;
        let b = p[self.plane.1] - self.centre.1;
        a * a + b * b
    }
}

#[cfg(test)]
mod tests {
    use super::super::march::{Algorithm, MarchPlan};
    use super::*;
    use crate::scene::Scene;
    use crate::scene::builder::{cuboid, plane, sphere, torus, union};

    fn plan(scene: &Scene) -> MarchPlan {
        MarchPlan::new(scene, &scene.analyse(), Algorithm::SceneAware).expect("a plan")
    }

    fn on_floor(rest: Node) -> Scene {
        let mut scene = Scene::seed();
        scene.root = union([plane([0.0, 1.0, 0.0], 0.0), rest]);
        scene
    }

    #[test]
    fn the_seed_column_is_marched_within_its_twists_circle() {
        let c = plan(&Scene::seed())
            .rest_cylinder
            .expect("the column's cylinder");
        assert_eq!(c.plane, Axis::Y.plane());
        assert_eq!(c.centre, (0.0, 0.0));
        // The box (0.4, 1.45, 0.4) rounded by 0.05: corners 0.45 from the axis on both sides.
        let extent = (2.0f64 * 0.45 * 0.45).sqrt();
        assert!(c.radius > extent && c.radius < extent + 0.02, "{c:?}");
    }

    #[test]
    fn translations_move_the_axis_and_a_bend_turns_about_z() {
        let bent = sphere(0.5).bend(0.5).translate([1.0, -2.0, 3.0]);
        let c = plan(&on_floor(bent))
            .rest_cylinder
            .expect("the bend's cylinder");
        assert_eq!(c.plane, (0, 1));
        assert_eq!(c.centre, (1.0, -2.0));
        assert!(c.radius > 0.5f64.hypot(0.5) && c.radius < 0.75, "{c:?}");
    }

    #[test]
    fn identity_wrappers_keep_the_cylinder_and_similarities_move_it() {
        let column = || {
            cuboid([0.5, 1.0, 0.5])
                .twist(Axis::Y, 1.0)
                .translate([1.0, 0.5, 2.0])
        };
        let of = |rest: Node| plan(&on_floor(rest)).rest_cylinder.expect("a cylinder");
        let plain = of(column());
        assert_eq!(of(column().rotate([0.3, 0.4, 0.5], 0.0)), plain);
        assert_eq!(of(column().scale(1.0).translate([0.0; 3])), plain);
        let doubled = of(column().scale(2.0));
        assert_eq!(doubled.centre, (4.0, 2.0));
        let extent = 2.0 * 0.5f64.hypot(0.5);
        assert!(
            doubled.radius > extent && doubled.radius < extent + 0.03,
            "{doubled:?}"
        );
        // A quarter turn about x takes the twist's y axis to z.
        let turned = of(column().rotate([1.0, 0.0, 0.0], 90.0));
        assert_eq!(turned.plane, Axis::Z.plane(), "{turned:?}");
    }

    #[test]
    fn other_rests_have_no_cylinder() {
        let twisted = || cuboid([0.5, 1.0, 0.5]).twist(Axis::Y, 1.0);
        let rotated = twisted().rotate([1.0, 0.0, 0.0], 30.0);
        let two = union([twisted(), twisted().translate([2.0, 0.0, 0.0])]);
        for rest in [rotated, two, torus(1.0, 0.25)] {
            assert_eq!(
                plan(&on_floor(rest.clone())).rest_cylinder,
                None,
                "{rest:?}"
            );
        }
    }
}
