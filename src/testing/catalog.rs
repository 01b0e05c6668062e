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
