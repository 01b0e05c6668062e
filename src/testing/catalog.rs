//! Small scenes that each exercise one primitive, operator or warp alone (over nothing else), for
//! the backend-against-reference tests, codegen tests and benchmarks.

use crate::scene::builder::*;
use crate::scene::{Axis, CheckerAxes, Material, Node, Scene, Settings};

fn framed(root: Node) -> Scene {
    let mut s = Scene::new(root.material(Material::new([0.8, 0.6, 0.4], 16.0, 0.3))).with_camera(
        [1.2, 1.6, -3.2],
        [0.0, 0.0, 0.0],
        45.0,
    );
    s.settings = Settings {
        far: 20.0,
        ..Settings::default()
    };
    s
}

/// One scene per primitive, operator and warp, named by the node kind it tests.
pub fn single_feature_scenes() -> Vec<(&'static str, Scene)> {
    let b = || cuboid([0.5, 0.5, 0.5]);
    let s = || sphere(0.6);
    vec![
        ("sphere", framed(sphere(0.8))),
        ("box", framed(cuboid([0.6, 0.4, 0.5]))),
        ("rounded_box", framed(rounded_box([0.6, 0.4, 0.5], 0.15))),
        ("plane", {
            let mut sc = framed(plane([0.1, 1.0, -0.2], 0.3));
            sc.settings.far = 40.0;
            sc
        }),
        (
            "torus",
            framed(torus(0.6, 0.2).rotate([1.0, 0.0, 0.0], 30.0)),
        ),
        ("cylinder", framed(cylinder(0.5, 0.7))),
        (
            "capsule",
            framed(capsule(0.35, 0.5).rotate([0.0, 0.0, 1.0], 40.0)),
        ),
        (
            "union",
            framed(union([
                s().translate([-0.4, 0.0, 0.0]),
                b().translate([0.5, 0.0, 0.3]),
            ])),
        ),
        (
            "intersection",
            framed(intersection([b().scale(1.3), sphere(0.85)])),
        ),
        (
            "subtract",
            framed(
                b().scale(1.2)
                    .subtract(sphere(0.5).translate([-0.3, 0.4, -0.4])),
            ),
        ),
        (
            "smooth_union",
            framed(smooth_union(
                0.3,
                [
                    s().translate([-0.35, 0.0, 0.0]),
                    s().translate([0.4, 0.2, 0.0]),
                ],
            )),
        ),
        (
            "smooth_intersection",
            framed(smooth_intersection(0.2, [b().scale(1.3), sphere(0.85)])),
        ),
        (
            "smooth_subtract",
            framed(
                b().scale(1.2)
                    .smooth_subtract(0.15, sphere(0.5).translate([-0.3, 0.4, -0.4])),
            ),
        ),
        ("translate", framed(s().translate([0.3, -0.2, 0.1]))),
        ("rotate", framed(b().rotate([1.0, 1.0, 0.0], 35.0))),
        ("scale", framed(torus(0.5, 0.2).scale(1.4))),
        (
            "twist",
            framed(cuboid([0.35, 0.9, 0.35]).twist(Axis::Y, 1.5)),
        ),
        ("bend", framed(cuboid([0.9, 0.12, 0.3]).bend(0.7))),
        (
            "repeat",
            framed(sphere(0.2).repeat([0.6, 0.0, 0.6]).intersection_with_box()),
        ),
        (
            "repeat_limited",
            framed(sphere(0.2).repeat_n([0.5, 0.5, 0.0], [3, 2, 1])),
        ),
        (
            "mirror",
            framed(s().scale(0.6).translate([0.5, 0.2, 0.0]).mirror(Axis::X)),
        ),
        ("round", framed(cuboid([0.4, 0.3, 0.4]).round(0.15))),
        (
            "onion",
            framed(
                sphere(0.8)
                    .onion(0.06)
                    .subtract(cuboid([1.0, 1.0, 0.5]).translate([0.0, 0.6, -0.5])),
            ),
        ),
        ("displace", framed(sphere(0.7).displace(0.05, 8.0))),
        ("checker", {
            let m = Material::new([0.9, 0.9, 0.9], 8.0, 0.0).with_checker(
                [0.1, 0.2, 0.6],
                0.25,
                CheckerAxes::XYZ,
            );
            framed(sphere(0.8).material(m))
        }),
    ]
}

impl Node {
    /// This node intersected with a 2×2×2 box around the origin (bounds an infinite repetition).
    fn intersection_with_box(self) -> Node {
        intersection([self, cuboid([1.0, 1.0, 1.0])])
    }
}

/// How many node kinds there are: one slot of [`kind_slot`] each.
pub const NODE_KINDS: usize = 23;

/// The slot of a node's kind, `0..NODE_KINDS`: an exhaustive `match`, so a new kind of [`Node`]
/// does not compile until it has a slot, and the test below fails until the catalogue
/// ([`single_feature_scenes`]) has a scene with it (and `tests/gpu_vs_cpu.rs` one with it at the
/// root).
pub fn kind_slot(n: &Node) -> usize {
    match n {
        Node::Sphere { .. } => 0,
        Node::Cuboid { .. } => 1,
        Node::Plane { .. } => 2,
        Node::Torus { .. } => 3,
        Node::Cylinder { .. } => 4,
        Node::Capsule { .. } => 5,
        Node::Union(_) => 6,
        Node::Intersection(_) => 7,
        Node::Subtract { .. } => 8,
        Node::SmoothUnion { .. } => 9,
        Node::SmoothIntersection { .. } => 10,
        Node::SmoothSubtract { .. } => 11,
        Node::Translate { .. } => 12,
        Node::Rotate { .. } => 13,
        Node::Scale { .. } => 14,
        Node::Twist { .. } => 15,
        Node::Bend { .. } => 16,
        Node::Repeat { .. } => 17,
        Node::Mirror { .. } => 18,
        Node::Round { .. } => 19,
        Node::Onion { .. } => 20,
        Node::Displace { .. } => 21,
        Node::Material { .. } => 22,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn walk(n: &Node, covered: &mut [bool; NODE_KINDS]) {
        covered[kind_slot(n)] = true;
        for (_, c) in n.children() {
            walk(c, covered);
        }
    }

    #[test]
    fn every_node_kind_is_in_a_catalogue_scene() {
        let mut covered = [false; NODE_KINDS];
        for (_, scene) in single_feature_scenes() {
            walk(&scene.root, &mut covered);
        }
        let missing: Vec<usize> = (0..NODE_KINDS).filter(|&k| !covered[k]).collect();
        assert!(
            missing.is_empty(),
            "kind slots with no catalogue scene: {missing:?}"
        );
    }
}
