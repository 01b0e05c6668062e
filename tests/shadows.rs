//! Soft shadows that have left the scene end early (`src/plan/shadow.rs`) with the same bits: at
//! every hit point of the CPU reference, towards every light and along directions of no light,
//! the shadow factor with the plan's end equals the one marched to the end (f32 and f64), on
//! the shipped scene with shadows, on scenes written here (a root transform, point lights, a
//! tilted floor, a light below the floor, a sphere wall) and on random scenes of the oracle's
//! generator with shadows turned on; and the end is taken (fewer samples) where it can be.
//! The kernel's copy of the test (`shadow_clear`) is checked by the GPU-vs-CPU suites, whose
//! pictures it must leave as they are.

use glam::DVec3;
use sdfmarch::cpu::Shader;
use sdfmarch::frame::Outcome;
use sdfmarch::oracle::generate::Profile;
use sdfmarch::oracle::scenes::random_scene;
use sdfmarch::plan::march::{Algorithm, MarchPlan};
use sdfmarch::plan::shadow::ShadowPlan;
use sdfmarch::real::Real;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Light, Scene, ShadowSettings};
use sdfmarch::vec3::V3;

const W: u32 = 40;
const H: u32 = 30;

/// Samples with and without the end, over every hit pixel and every direction of `scene`.
#[derive(Debug, Default, Clone, Copy)]
struct Count {
    rays: usize,
    with_end: u64,
    to_the_end: u64,
}

/// Checks every shadow ray of `scene` in precision `T`; panics naming the first that differs.
fn check<T: Real>(name: &str, scene: &Scene) -> Count {
    let analysis = scene.analyse();
    let shader = Shader::<T>::new(scene, &analysis, W, H);
    let eye = V3::of(scene.camera.eye);
    let mut count = Count::default();
    // Towards each light and along two directions no light has.
    let mut dirs: Vec<Option<DVec3>> = scene
        .lights
        .iter()
        .map(|l| match l {
            Light::Directional { direction, .. } => Some(-direction.normalize()),
            Light::Point { .. } => None,
        })
        .collect();
    dirs.push(Some(DVec3::new(0.3, 0.9, -0.2).normalize()));
    dirs.push(Some(DVec3::new(-0.8, 0.1, 0.5).normalize()));
    for y in 0..H {
        for x in 0..W {
            let rd = shader.ray_dir(x, y);
            let m = shader.march_primary(eye, rd);
            if m.outcome != Outcome::Hit {
                continue;
            }
            let p = eye + rd * m.t;
            let start = T::of(10.0) * shader.epsilon(m.t);
            for (k, dir) in dirs.iter().enumerate() {
                let (l, max_t) = match dir {
                    Some(d) => (V3::of(*d), T::of(scene.settings.far)),
                    None => {
                        let Light::Point { position, .. } = &scene.lights[k] else {
                            unreachable!()
                        };
                        let to = V3::of(*position) - p;
                        (to.normalize(), to.length())
                    }
                };
                let (a, na) = shader.soft_shadow_samples(p, l, start, max_t, true);
                let (b, nb) = shader.soft_shadow_samples(p, l, start, max_t, false);
                assert!(
                    a.to_bits_f64() == b.to_bits_f64(),
                    "{name} ({x}, {y}) towards {:?}: {a:?} with the end after {na} samples, \
                     {b:?} marched to the end ({nb} samples)",
                    l.f64()
                );
                assert!(na <= nb, "{name} ({x}, {y}): {na} > {nb} samples");
                count.rays += 1;
                count.with_end += u64::from(na);
                count.to_the_end += u64::from(nb);
            }
        }
    }
    count
}

/// Both precisions.
fn check_both(name: &str, scene: &Scene) -> (Count, Count) {
    (check::<f32>(name, scene), check::<f64>(name, scene))
}

trait Bits {
    fn to_bits_f64(self) -> u64;
}

impl<T: Real> Bits for T {
    fn to_bits_f64(self) -> u64 {
        // f32 widens exactly, so equal bits stay equal.
        self.f64().to_bits()
    }
}

fn shadowed(mut scene: Scene) -> Scene {
    scene.settings.shadows = Some(ShadowSettings::default());
    scene
}

fn planned(scene: &Scene) -> bool {
    MarchPlan::new(scene, &scene.analyse(), Algorithm::SceneAware)
        .and_then(|m| ShadowPlan::new(&m))
        .is_some()
}

/// The scenes written here: objects on a floor seen through a root transform, lit by a
/// directional and a point light; a tilted floor; a light from below the floor; a wall of
/// spheres.
fn written() -> Vec<(&'static str, Scene)> {
    let objects = || {
        union([
            sphere(0.6).translate([-1.2, 0.6, 0.0]),
            cuboid([0.4, 0.7, 0.4]).translate([0.6, 0.7, 0.3]),
            torus(0.5, 0.2).translate([0.0, 0.2, 1.4]),
            plane([0.0, 1.0, 0.0], 0.0),
        ])
    };
    let lit = |s: Scene| {
        let mut s = shadowed(s.with_camera([0.5, 2.5, -5.0], [0.0, 0.5, 0.0], 45.0));
        s.lights = vec![
            Light::Directional {
                direction: DVec3::new(0.4, -1.0, 0.5),
                color: DVec3::ONE,
                intensity: 1.0,
            },
            Light::Point {
                position: DVec3::new(-2.0, 3.0, -1.0),
                color: DVec3::ONE,
                intensity: 4.0,
            },
        ];
        s
    };
    let rooted = lit(Scene::new(
        objects()
            .rotate([0.0, 1.0, 0.0], 25.0)
            .translate([0.2, 0.0, -0.1]),
    ));
    let tilted = lit(Scene::new(union([
        sphere(0.5).translate([0.0, 0.8, 0.0]),
        plane([0.2, 1.0, -0.1], 0.3),
    ])));
    let mut below = lit(Scene::new(objects()));
    below.lights = vec![Light::Directional {
        direction: DVec3::new(0.2, 1.0, 0.1),
        color: DVec3::ONE,
        intensity: 1.0,
    }];
    let wall = lit(Scene::new(union(
        (0..96)
            .map(|i| {
                sphere(0.15).translate([
                    f64::from(i % 12) * 0.4 - 2.2,
                    0.15,
                    f64::from(i / 12) * 0.4,
                ])
            })
            .chain([plane([0.0, 1.0, 0.0], 0.0)]),
    )));
    vec![
        ("objects under a root transform", rooted),
        ("a tilted floor", tilted),
        ("lit from below the floor", below),
        ("a wall of spheres", wall),
    ]
}

#[test]
fn shadows_that_leave_the_scene_end_with_the_same_bits() {
    let text = include_str!("../scenes/primitives.ron");
    let primitives = Scene::from_ron_str(text, "primitives.ron").unwrap();
    let mut scenes = vec![("scenes/primitives.ron", primitives)];
    scenes.extend(written());
    for (name, scene) in &scenes {
        assert!(planned(scene), "{name}: a shadow plan");
        let (f32c, f64c) = check_both(name, scene);
        eprintln!("{name}: f32 {f32c:?}, f64 {f64c:?}");
        assert!(f32c.rays > 300, "{name}: {f32c:?}");
    }
    // Where the plan can end them, it does: the primitives' shadows take fewer samples.
    let (c, _) = check_both("scenes/primitives.ron", &scenes[0].1);
    assert!(
        (c.with_end as f64) < 0.8 * c.to_the_end as f64,
        "scenes/primitives.ron: {c:?}"
    );
}

#[test]
fn random_scenes_keep_their_shadows() {
    let (mut with_plan, mut ended) = (0, 0);
    for seed in 0..40u64 {
        let (scene, _) = random_scene(9100 + seed, &Profile::default());
        let scene = shadowed(scene);
        let name = format!("random scene {}", 9100 + seed);
        let (a, b) = check_both(&name, &scene);
        if planned(&scene) {
            with_plan += 1;
        }
        if a.with_end < a.to_the_end || b.with_end < b.to_the_end {
            ended += 1;
        }
    }
    eprintln!("40 random scenes: {with_plan} with a shadow plan, {ended} with shadows ended early");
    // Most of the generator's scenes are bounded without twists or bends (37 of these 40).
    assert!(
        with_plan >= 20 && ended >= 20,
        "{with_plan} planned, {ended} ended"
    );
}

#[test]
fn twisted_and_naive_scenes_march_their_shadows_to_the_end() {
    // The seed's column is twisted: no plan, every shadow marched as before.
    assert!(!planned(&shadowed(Scene::seed())));
    let (a, b) = check_both("the seed with shadows", &shadowed(Scene::seed()));
    assert_eq!((a.with_end, b.with_end), (a.to_the_end, b.to_the_end));
}

#[test]
fn kernels_end_shadows_only_where_planned() {
    use sdfmarch::Precision;
    use sdfmarch::codegen::{self, Variant};
    let text = include_str!("../scenes/primitives.ron");
    let primitives = Scene::from_ron_str(text, "primitives.ron").unwrap();
    let source = |scene: &Scene, precision, variant| {
        codegen::generate(scene, &scene.analyse(), precision, variant).standalone_source()
    };
    for precision in [Precision::F32, Precision::F64] {
        for variant in [Variant::Specialised, Variant::AllFeatures] {
            let k = source(&primitives, precision, variant);
            assert!(
                k.contains("bool shadow_clear(") && k.contains("#define SHADOW_EXIT"),
                "{precision:?} {variant:?}"
            );
        }
        let naive = source(&primitives, precision, Variant::Naive);
        let seed = source(&shadowed(Scene::seed()), precision, Variant::Specialised);
        let mut unshadowed = primitives.clone();
        unshadowed.settings.shadows = None;
        let unshadowed = source(&unshadowed, precision, Variant::Specialised);
        for (what, k) in [("naive", naive), ("seed", seed), ("no shadows", unshadowed)] {
            assert!(
                !k.contains("bool shadow_clear(") && !k.contains("#define SHADOW_EXIT"),
                "{what} {precision:?}"
            );
        }
    }
}
