//! Random scenes around generated trees: a root of any kind, an optional floor, a camera that
//! frames the tree from outside every solid (checked with the oracle's field), one to three
//! lights, random shading settings, and sometimes a scene moved far from the origin or scaled by
//! 10^±k with the camera (so the precision guards of f32 come into play).

use glam::DVec3;

use super::field::Field;
use super::generate::{Generator, Kind, Profile, kind_pairs, material};
use crate::rng::Rng;
use crate::scene::builder::*;
use crate::scene::{
    AoSettings, Background, Camera, Light, Node, NormalMethod, Scene, Settings, ShadowSettings,
};

/// The stride through [`kind_pairs`] of the forced pairs: prime to their number (17 × 23).
pub const PAIR_STRIDE: u64 = 97;

/// How a random scene was made, besides its tree.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Framing {
    /// The factor the whole scene (tree, camera, lights, far plane) was scaled by.
    pub scale: f64,
    /// The offset the whole scene was moved by.
    pub offset: DVec3,
}

/// A random scene of a seed, with how it was framed. Deterministic in the seed. Even seeds
/// force the tree's root and its first child to a (parent, child) pair of kinds, the pairs of
/// [`kind_pairs`] in a stride of [`PAIR_STRIDE`] (so neighbouring seeds get unlike pairs), so
/// every 2 × 391 consecutive seeds hold every pair that makes a valid scene; odd seeds draw the
/// root's kind freely.
pub fn random_scene(seed: u64, profile: &Profile) -> (Scene, Framing) {
    let pairs = kind_pairs();
    let pick = |k: u64| pairs[((k * PAIR_STRIDE) % pairs.len() as u64) as usize];
    let forced = (seed % 2 == 0).then(|| pick(seed / 2));
    for attempt in 0..32u64 {
        let sub = seed.wrapping_mul(0x100_0000_01B3).wrapping_add(attempt);
        if let Some(s) = attempt_scene(forced, sub, profile) {
            return s;
        }
    }
    // Every attempt put the camera inside a solid or saw nothing: a plain sphere (never
    // happens with the default profile; `tests/oracle.rs` counts the fallbacks).
    let scene = Scene::new(sphere(1.0)).with_camera([0.0, 0.0, -4.0], [0.0; 3], 45.0);
    (
        scene,
        Framing {
            scale: 1.0,
            offset: DVec3::ZERO,
        },
    )
}

fn attempt_scene(
    forced: Option<(Kind, Kind)>,
    sub: u64,
    profile: &Profile,
) -> Option<(Scene, Framing)> {
    let mut g = Generator::new(sub, *profile);
    let root_kind = g.rng.pick(&Kind::ALL);
    let depth = g.rng.int(1, profile.max_depth.max(1));
    let mut root = match forced {
        Some((parent, child)) => g.pair(parent, child, depth),
        None => g.tree(root_kind, depth),
    };
    if g.rng.chance(0.3) {
        root = root.material(material(&mut g.rng));
    }
    if g.rng.chance(0.4) {
        let floor = plane([0.0, 1.0, 0.0], g.rng.range(0.8, 1.4)).material(material(&mut g.rng));
        root = if g.rng.chance(0.5) {
            union([root, floor])
        } else {
            union([floor, root])
        };
    }
    let rng = &mut g.rng;
    let camera = camera(rng, &root)?;
    let mut scene = Scene {
        camera,
        lights: lights(rng),
        background: background(rng),
        ambient: rng.vec(0.05, 0.3),
        exposure: rng.range(1.0, 2.0),
        settings: settings(rng),
        root,
    };
    let mut framing = Framing {
        scale: 1.0,
        offset: DVec3::ZERO,
    };
    let roll = rng.unit();
    if roll < 0.1 {
        framing.scale = if rng.chance(0.7) {
            10f64.powf(rng.range(1.0, 4.5))
        } else {
            10f64.powf(-rng.range(1.0, 3.0))
        };
        scene = scaled(scene, framing.scale, rng.chance(0.5));
    } else if roll < 0.18 {
        framing.offset = rng.unit_vec() * 10f64.powf(rng.range(2.0, 4.5));
        scene = moved(scene, framing.offset, rng.chance(0.5));
    }
    scene.validate().ok()?;
    // Only scenes the oracle decides exactly (no infinite repetition of an unbounded child).
    if Field::new(&scene.root).is_approximate() {
        return None;
    }
    Some((scene, framing))
}

/// A camera outside every solid that sees the tree (at least 6 of a coarse 12 × 9 grid of rays
/// cross a surface within 12 units), or `None`.
fn camera(rng: &mut Rng, root: &Node) -> Option<Camera> {
    let field = Field::new(root);
    for _ in 0..8 {
        let dir = {
            let az = rng.range(0.0, std::f64::consts::TAU);
            let el = rng.range(-0.5, 1.2);
            DVec3::new(az.cos() * el.cos(), el.sin(), az.sin() * el.cos())
        };
        let target = rng.vec(-0.3, 0.3);
        let dist = rng.range(2.6, 4.5);
        let eye = target + dir * dist;
        if field.d(eye) < 0.2 {
            continue;
        }
        let cam = Camera {
            eye,
            target,
            up: DVec3::Y,
            fov: rng.range(35.0, 60.0),
        };
        if sees_enough(&field, &cam) {
            return Some(cam);
        }
    }
    None
}

fn sees_enough(field: &Field, cam: &Camera) -> bool {
    let rays = super::camera::Rays::new(cam, 12, 9);
    let spacing = super::trace::Spacing {
        near: 0.015,
        rel: 0.01,
    };
    let hits = (0..9)
        .flat_map(|y| (0..12).map(move |x| (x, y)))
        .filter(|&(x, y)| {
            super::trace::first_crossing(field, cam.eye, rays.dir(x, y), 0.0, 12.0, &spacing)
                .is_some()
        })
        .count();
    hits >= 6
}

fn lights(rng: &mut Rng) -> Vec<Light> {
    (0..rng.int(1, 3))
        .map(|_| {
            if rng.chance(0.5) {
                Light::Point {
                    position: rng.vec(-5.0, 5.0) + DVec3::new(0.0, 6.0, 0.0),
                    color: rng.vec(0.5, 1.0),
                    intensity: rng.range(0.5, 1.2),
                }
            } else {
                Light::Directional {
                    direction: DVec3::new(rng.range(-1.0, 1.0), -1.0, rng.range(-1.0, 1.0)),
                    color: rng.vec(0.5, 1.0),
                    intensity: rng.range(0.5, 1.2),
                }
            }
        })
        .collect()
}

fn background(rng: &mut Rng) -> Background {
    if rng.chance(0.5) {
        Background::Color(rng.vec(0.0, 0.5))
    } else {
        Background::Gradient {
            top: rng.vec(0.2, 0.8),
            bottom: rng.vec(0.0, 0.3),
        }
    }
}

fn settings(rng: &mut Rng) -> Settings {
    Settings {
        max_steps: 1024,
        normals: if rng.chance(0.5) {
            NormalMethod::Central
        } else {
            NormalMethod::Tetrahedron
        },
        ao: rng.chance(0.6).then(|| AoSettings {
            samples: rng.int(1, 5),
            spacing: rng.range(0.05, 0.15),
            strength: rng.range(0.5, 3.0),
        }),
        shadows: rng.chance(0.3).then(|| ShadowSettings {
            hardness: rng.range(4.0, 16.0),
            max_steps: 48,
        }),
        far: 30.0,
        ..Settings::default()
    }
}

fn lights_moved(lights: &mut [Light], f: impl Fn(DVec3) -> DVec3) {
    for l in lights {
        if let Light::Point { position, .. } = l {
            *position = f(*position);
        }
    }
}

/// The scene scaled by `s` about the origin: the tree (a `Scale` at the root, or under a one-child
/// union), camera, point lights, far plane and AO spacing. Small scenes (s < 1) also scale the
/// absolute epsilons; large ones keep them, so the f32 precision guard raises them.
pub fn scaled(mut scene: Scene, s: f64, at_root: bool) -> Scene {
    let node = scene.root.scale(s);
    scene.root = if at_root { node } else { union([node]) };
    scene.camera.eye *= s;
    scene.camera.target *= s;
    lights_moved(&mut scene.lights, |p| p * s);
    let st = &mut scene.settings;
    st.far *= s;
    if let Some(ao) = &mut st.ao {
        ao.spacing *= s;
    }
    if s < 1.0 {
        st.hit_epsilon_floor *= s;
        st.normal_epsilon *= s;
    }
    scene
}

/// The scene moved by `offset`: the tree (a `Translate` at the root, or under a one-child union),
/// camera and point lights.
pub fn moved(mut scene: Scene, offset: DVec3, at_root: bool) -> Scene {
    let node = scene.root.translate(offset);
    scene.root = if at_root { node } else { union([node]) };
    scene.camera.eye += offset;
    scene.camera.target += offset;
    lights_moved(&mut scene.lights, |p| p + offset);
    scene
}
