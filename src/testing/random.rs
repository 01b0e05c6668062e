//! A seeded random-scene generator: trees of random primitives, operators, warps and materials of
//! bounded depth, always valid, framed by the camera. The GPU tests render many of them on every
//! backend to find the codegen bugs no hand-written scene would.

use glam::DVec3;

use crate::scene::builder::*;
use crate::scene::{
    AoSettings, Axis, Background, Camera, CheckerAxes, Light, Material, Node, NormalMethod, Scene,
    Settings, ShadowSettings,
};

pub use crate::rng::Rng;

fn material(rng: &mut Rng) -> Material {
    let mut m = Material::new(
        rng.vec(0.1, 1.0),
        rng.range(2.0, 40.0),
        if rng.chance(0.6) {
            rng.range(0.0, 0.8)
        } else {
            0.0
        },
    );
    if rng.chance(0.25) {
        let axes = [
            CheckerAxes::XZ,
            CheckerAxes::XY,
            CheckerAxes::YZ,
            CheckerAxes::XYZ,
        ][rng.below(4) as usize];
        m = m.with_checker(rng.vec(0.0, 1.0), rng.range(0.15, 0.6), axes);
    }
    m
}

fn primitive(rng: &mut Rng) -> Node {
    match rng.below(6) {
        0 => sphere(rng.range(0.2, 0.7)),
        1 => cuboid(rng.vec(0.15, 0.6)),
        2 => {
            let half = rng.vec(0.2, 0.6);
            rounded_box(half, rng.range(0.0, half.min_element()))
        }
        3 => torus(rng.range(0.3, 0.6), rng.range(0.05, 0.2)),
        4 => cylinder(rng.range(0.1, 0.5), rng.range(0.1, 0.6)),
        _ => capsule(rng.range(0.1, 0.35), rng.range(0.0, 0.5)),
    }
}

fn node(rng: &mut Rng, depth: u32) -> Node {
    if depth == 0 || rng.chance(0.25) {
        return primitive(rng);
    }
    let d = depth - 1;
    let kids =
        |rng: &mut Rng| -> Vec<Node> { (0..1 + rng.below(3)).map(|_| node(rng, d)).collect() };
    match rng.below(19) {
        0 => union(kids(rng)),
        1 => intersection(kids(rng)),
        2 => node(rng, d).subtract(node(rng, d)),
        3 => smooth_union(rng.range(0.05, 0.5), kids(rng)),
        4 => smooth_intersection(rng.range(0.05, 0.4), kids(rng)),
        5 => node(rng, d).smooth_subtract(rng.range(0.05, 0.3), node(rng, d)),
        6 => node(rng, d).translate(rng.vec(-0.6, 0.6)),
        7 => node(rng, d).rotate(
            rng.vec(-1.0, 1.0) + DVec3::new(0.0, 1e-3, 0.0),
            rng.range(-180.0, 180.0),
        ),
        8 => node(rng, d).scale(rng.range(0.5, 1.5)),
        9 => node(rng, d).twist(rng.pick(&Axis::ALL), rng.range(-3.0, 3.0)),
        10 => node(rng, d).bend(rng.range(-1.0, 1.0)),
        11 => {
            let period = DVec3::new(
                if rng.chance(0.6) {
                    rng.range(1.0, 1.6)
                } else {
                    0.0
                },
                0.0,
                if rng.chance(0.6) {
                    rng.range(1.0, 1.6)
                } else {
                    0.0
                },
            );
            primitive(rng)
                .scale(0.6)
                .repeat_n(period, [1 + rng.below(3), 1, 1 + rng.below(3)])
        }
        12 => node(rng, d).mirror(rng.pick(&Axis::ALL)),
        13 => node(rng, d).round(rng.range(0.0, 0.1)),
        14 => node(rng, d).onion(rng.range(0.02, 0.1)),
        15 => node(rng, d).displace(rng.range(0.0, 0.06), rng.range(2.0, 10.0)),
        _ => node(rng, d).material(material(rng)),
    }
}

/// A random, valid scene of at most `max_depth` operator levels, seen from a camera that frames
/// the origin, over a floor when `floor` falls so (about half the scenes).
pub fn random_scene(seed: u64, max_depth: u32) -> Scene {
    let mut rng = Rng::new(seed);
    let mut root = node(&mut rng, max_depth).material(material(&mut rng));
    if rng.chance(0.5) {
        let floor = plane([0.0, 1.0, 0.0], rng.range(0.8, 1.5)).material(material(&mut rng));
        root = union([root, floor]);
    }
    let angle = rng.range(0.0, std::f64::consts::TAU);
    let dist = rng.range(2.2, 3.2);
    let eye = DVec3::new(angle.cos() * dist, rng.range(0.5, 2.5), angle.sin() * dist);
    let light = if rng.chance(0.5) {
        Light::Point {
            position: rng.vec(-5.0, 5.0) + DVec3::new(0.0, 6.0, 0.0),
            color: rng.vec(0.6, 1.0),
            intensity: rng.range(0.7, 1.3),
        }
    } else {
        Light::Directional {
            direction: DVec3::new(rng.range(-1.0, 1.0), -1.0, rng.range(-1.0, 1.0)),
            color: rng.vec(0.6, 1.0),
            intensity: rng.range(0.7, 1.3),
        }
    };
    let settings = Settings {
        max_steps: 200,
        normals: if rng.chance(0.5) {
            NormalMethod::Central
        } else {
            NormalMethod::Tetrahedron
        },
        ao: rng.chance(0.6).then(|| AoSettings {
            samples: 1 + rng.below(5),
            spacing: rng.range(0.05, 0.15),
            strength: rng.range(0.5, 3.0),
        }),
        shadows: rng.chance(0.3).then(|| ShadowSettings {
            hardness: rng.range(4.0, 16.0),
            max_steps: 32,
        }),
        far: 30.0,
        ..Settings::default()
    };
    Scene {
        camera: Camera {
            eye,
            target: rng.vec(-0.3, 0.3),
            up: DVec3::Y,
            fov: rng.range(35.0, 60.0),
        },
        lights: vec![light],
        background: if rng.chance(0.5) {
            Background::Color(rng.vec(0.0, 0.5))
        } else {
            Background::Gradient {
                top: rng.vec(0.2, 0.8),
                bottom: rng.vec(0.0, 0.3),
            }
        },
        ambient: rng.vec(0.05, 0.3),
        exposure: rng.range(1.0, 2.0),
        settings,
        root,
    }
}
