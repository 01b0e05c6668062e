//! Analytic checks of the CPU reference, instantiated for f32 and f64 (one suite per precision,
//! fidget-style), with awkward inputs: odd sizes, tiny and huge objects.

use sdfmarch::cpu::Shader;
use sdfmarch::cpu::program::Program;
use sdfmarch::cpu::sdf::eval;
use sdfmarch::frame::{NO_MATERIAL, Outcome};
use sdfmarch::real::Real;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Axis, CheckerAxes, Material, Node, Scene, Settings};
use sdfmarch::vec3::V3;
use sdfmarch::{Precision, cpu};

use sdfmarch::testing::random::Rng;

fn program<T: Real>(scene: &Scene) -> Program<T> {
    Program::new(scene, &scene.analyse())
}

fn field<T: Real>(scene: &Scene, p: glam::DVec3) -> f64 {
    eval(&program::<T>(scene).root, V3::of(p)).d.f64()
}

fn sphere_hit_distance_and_normal<T: Real>() {
    let centre = glam::DVec3::new(0.3, 0.2, 1.0);
    let r = 0.75;
    let scene = Scene::new(sphere(r).translate(centre)).with_camera(
        [0.0, 0.0, -4.0],
        centre.to_array(),
        40.0,
    );
    let a = scene.analyse();
    let (w, h) = (33, 33); // odd: the centre pixel's ray goes through the sphere's centre
    let shader = Shader::<T>::new(&scene, &a, w, h);
    let px = shader.pixel(16, 16);
    let expect = (scene.camera.eye - centre).length() - r;
    let eps = scene
        .settings
        .hit_epsilon_floor
        .max(scene.settings.hit_epsilon * expect);
    assert_eq!(px.outcome, Outcome::Hit);
    let got = f64::from(px.t);
    assert!(
        got <= expect + 1e-6 && got >= expect - eps - 1e-5,
        "hit distance {got}, expected {expect} within eps {eps}"
    );
    // The normal at a hit point is the normalised offset from the centre.
    let mut rng = Rng::new(7);
    for _ in 0..50 {
        let dir = rng.vec(-1.0, 1.0).normalize();
        let p = centre + dir * r;
        let n = shader.normal(V3::of(p), T::of(1e-3), V3::of(glam::DVec3::X));
        let n = glam::DVec3::new(n.x.f64(), n.y.f64(), n.z.f64());
        assert!((n - dir).length() < 2e-3, "normal {n:?}, expected {dir:?}");
    }
    // The tetrahedron method agrees.
    let mut s2 = scene.clone();
    s2.settings.normals = sdfmarch::scene::NormalMethod::Tetrahedron;
    let shader2 = Shader::<T>::new(&s2, &s2.analyse(), w, h);
    let n = shader2.normal(
        V3::of(centre + glam::DVec3::Y * r),
        T::of(1e-3),
        V3::of(glam::DVec3::X),
    );
    assert!((n.y.f64() - 1.0).abs() < 1e-3, "tetrahedron normal {n:?}");
}

fn checker_alternates<T: Real>() {
    let m = Material::new([1.0, 1.0, 1.0], 8.0, 0.0).with_checker(
        [0.0, 0.0, 0.0],
        0.5,
        CheckerAxes::XZ,
    );
    let scene = Scene::new(plane([0.0, 1.0, 0.0], 0.0).material(m));
    let a = scene.analyse();
    let shader = Shader::<T>::new(&scene, &a, 8, 8);
    let mat = 1; // the plane's material (0 is the default)
    let at = |x: f64, z: f64| {
        shader
            .albedo(mat, V3::of(glam::DVec3::new(x, 0.0, z)))
            .x
            .f64()
    };
    for i in -4..4 {
        for j in -4..4 {
            let (x, z) = (f64::from(i) * 0.5 + 0.25, f64::from(j) * 0.5 + 0.25);
            let here = at(x, z);
            assert_ne!(here, at(x + 0.5, z), "cells ({i},{j}) and ({},{j})", i + 1);
            assert_ne!(here, at(x, z + 0.5), "cells ({i},{j}) and ({i},{})", j + 1);
            assert_eq!(here, at(x + 0.5, z + 0.5), "diagonal cells share a colour");
            // The height above the floor does not change an XZ checker.
            assert_eq!(
                here,
                shader
                    .albedo(mat, V3::of(glam::DVec3::new(x, -1e-4, z)))
                    .x
                    .f64()
            );
        }
    }
}

fn union_takes_nearer_material<T: Real>() {
    let red = Material::new([1.0, 0.0, 0.0], 8.0, 0.0);
    let blue = Material::new([0.0, 0.0, 1.0], 8.0, 0.0);
    let scene = Scene::new(union([
        sphere(0.5).translate([-1.0, 0.0, 0.0]).material(red),
        sphere(0.5).translate([1.0, 0.0, 0.0]).material(blue),
    ]));
    let a = scene.analyse();
    let prog = program::<T>(&scene);
    let left = eval(&prog.root, V3::of(glam::DVec3::new(-0.6, 0.1, 0.0)));
    let right = eval(&prog.root, V3::of(glam::DVec3::new(0.7, -0.1, 0.2)));
    assert_eq!(a.materials.materials[left.mat as usize].color.x, 1.0);
    assert_eq!(a.materials.materials[right.mat as usize].color.z, 1.0);
    assert!((left.d.f64() - ((0.4f64 * 0.4 + 0.01).sqrt() - 0.5)).abs() < 1e-6);
    // A render: the left half of the image sees red, the right half blue, the middle misses.
    let scene = scene.with_camera([0.0, 0.0, -5.0], [0.0, 0.0, 0.0], 50.0);
    let f = cpu::render(&scene, 41, 21, precision::<T>(), &|_| {});
    let (l, r, mid) = (f.index(16, 10), f.index(24, 10), f.index(20, 10));
    assert_eq!(a.materials.materials[f.material[l] as usize].color.x, 1.0);
    assert_eq!(a.materials.materials[f.material[r] as usize].color.z, 1.0);
    assert_eq!(f.material[mid], NO_MATERIAL);
    assert_eq!(f.color[mid][3], 0.0);
    assert_eq!(f.color[l][3], 1.0);
}

fn precision<T: Real>() -> Precision {
    if std::mem::size_of::<T>() == 4 {
        Precision::F32
    } else {
        Precision::F64
    }
}

fn twist_of_rate_zero_equals_child<T: Real>() {
    let child = rounded_box([0.4, 1.0, 0.3], 0.05).translate([0.2, 0.0, 0.1]);
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        let a = Scene::new(child.clone());
        let b = Scene::new(child.clone().twist(axis, 0.0));
        let (pa, pb) = (program::<T>(&a), program::<T>(&b));
        let mut rng = Rng::new(11);
        for _ in 0..500 {
            let p = V3::of(rng.vec(-3.0, 3.0));
            assert_eq!(eval(&pa.root, p), eval(&pb.root, p));
        }
        assert_eq!(b.analyse().lipschitz(), 1.0);
    }
}

/// Largest central-difference gradient norm of a scene's field over random points that satisfy
/// `keep`.
fn max_gradient(scene: &Scene, range: f64, seed: u64, keep: &dyn Fn(glam::DVec3) -> bool) -> f64 {
    let mut rng = Rng::new(seed);
    let h = 1e-5;
    let mut worst = 0.0f64;
    let mut kept = 0;
    while kept < 3000 {
        let p = rng.vec(-range, range);
        if !keep(p) {
            continue;
        }
        kept += 1;
        let g = glam::DVec3::new(
            field::<f64>(scene, p + glam::DVec3::X * h)
                - field::<f64>(scene, p - glam::DVec3::X * h),
            field::<f64>(scene, p + glam::DVec3::Y * h)
                - field::<f64>(scene, p - glam::DVec3::Y * h),
            field::<f64>(scene, p + glam::DVec3::Z * h)
                - field::<f64>(scene, p - glam::DVec3::Z * h),
        ) / (2.0 * h);
        worst = worst.max(g.length());
    }
    worst
}

/// Radial distance of p from a coordinate axis.
fn radial(p: glam::DVec3, axis: Axis) -> f64 {
    let (a, b) = axis.plane();
    (p[a] * p[a] + p[b] * p[b]).sqrt()
}

fn warp_cases() -> Vec<(&'static str, Node, Option<Axis>)> {
    vec![
        (
            "twist y 1",
            cuboid([0.5, 1.5, 0.5]).twist(Axis::Y, 1.0),
            Some(Axis::Y),
        ),
        (
            "twist y 4",
            cuboid([0.5, 1.5, 0.2]).twist(Axis::Y, 4.0),
            Some(Axis::Y),
        ),
        (
            "twist x 2",
            cuboid([1.5, 0.3, 0.6]).twist(Axis::X, -2.0),
            Some(Axis::X),
        ),
        (
            "twist z of a plane",
            plane([0.0, 1.0, 0.2], 0.0).twist(Axis::Z, 0.7),
            Some(Axis::Z),
        ),
        ("bend 0.8", cuboid([1.0, 0.1, 0.3]).bend(0.8), Some(Axis::Z)),
        ("displace", sphere(1.0).displace(0.1, 6.0), None),
        (
            "twisted displaced",
            sphere(0.8).displace(0.05, 5.0).twist(Axis::Y, 2.0),
            Some(Axis::Y),
        ),
    ]
}

#[test]
fn warp_lipschitz_bounds_hold_at_random_points() {
    // The bound of a twist or bend holds within its reach R of the warp axis (the child's radial
    // extent); beyond R the field is rescaled to stay a conservative distance bound (next test).
    for (name, node, axis) in warp_cases() {
        let scene = Scene::new(node);
        let a = scene.analyse();
        let bound = a.lipschitz();
        let reach = a
            .nodes
            .iter()
            .filter_map(|n| n.reach)
            .fold(f64::INFINITY, f64::min);
        let keep = |p: glam::DVec3| axis.is_none_or(|ax| radial(p, ax) <= reach);
        for (range, seed) in [(reach.min(4.0), 1), (4.0, 2)] {
            let measured = max_gradient(&scene, range, seed, &keep);
            assert!(
                measured <= bound * (1.0 + 1e-3),
                "{name}: measured gradient norm {measured:.4} exceeds the Lipschitz bound {bound:.4}"
            );
        }
    }
}

#[test]
fn warped_fields_divided_by_their_bound_never_overestimate_the_distance() {
    // Everywhere, near and far from the axis: no surface lies within |d(p)| / L of p (the
    // unbounding-sphere property sphere tracing relies on). Sampled: the field keeps its sign in
    // the ball of that radius.
    for (name, node, _) in warp_cases() {
        let scene = Scene::new(node);
        let bound = scene.analyse().lipschitz();
        let mut rng = Rng::new(99);
        for i in 0..300 {
            let range = if i % 2 == 0 { 2.0 } else { 12.0 };
            let p = rng.vec(-range, range);
            let d = field::<f64>(&scene, p) / bound;
            for _ in 0..60 {
                let dir = rng.vec(-1.0, 1.0).normalize();
                let q = p + dir * (d.abs() * rng.unit().cbrt() * 0.999);
                let dq = field::<f64>(&scene, q);
                assert!(
                    dq * d.signum() > -1e-9,
                    "{name}: the field changes sign within |d|/L = {:.4} of {p:?} (at {q:?}: {dq})",
                    d.abs()
                );
            }
        }
    }
}

#[test]
fn stepping_by_the_bound_never_overshoots_a_twisted_column() {
    // d / L must be a lower bound of the true distance: march many rays in f64 and check that no
    // step lands inside the surface (field < -epsilon) at the step where it stops.
    let scene = Scene::new(cuboid([0.5, 2.0, 0.5]).twist(Axis::Y, 3.0)).with_camera(
        [0.0, 0.5, -5.0],
        [0.0, 0.0, 0.0],
        50.0,
    );
    let a = scene.analyse();
    let shader = Shader::<f64>::new(&scene, &a, 64, 64);
    let mut inside = 0;
    for y in 0..64 {
        for x in 0..64 {
            let rd = shader.ray_dir(x, y);
            let (t, _, outcome, _) = shader.march(V3::of(scene.camera.eye), rd);
            if outcome == Outcome::Hit {
                let p = V3::of(scene.camera.eye) + rd * t;
                if shader.map(p).d < -1e-3 {
                    inside += 1;
                }
            }
        }
    }
    assert_eq!(inside, 0, "{inside} rays stopped inside the surface");
}

#[test]
fn awkward_sizes_and_scales_render_finite() {
    let scenes = [
        Scene::new(sphere(1e-4)).with_camera([0.0, 0.0, -5e-4], [0.0, 0.0, 0.0], 45.0),
        Scene::new(sphere(1e5)).with_camera([0.0, 0.0, -5e5], [0.0, 0.0, 0.0], 45.0),
        // The camera inside a solid.
        Scene::new(sphere(2.0)).with_camera([0.0, 0.0, -0.5], [0.0, 0.0, 1.0], 45.0),
    ];
    for mut scene in scenes {
        let extent = scene.camera.eye.length() * 4.0;
        scene.settings.far = extent.max(10.0);
        scene.settings.hit_epsilon_floor = 1e-7;
        scene.settings.normal_epsilon = extent * 1e-5;
        scene.settings.ao = None;
        scene.validate().unwrap();
        for p in [Precision::F32, Precision::F64] {
            for (w, h) in [(27, 51), (1, 1), (2, 3)] {
                let f = cpu::render(&scene, w, h, p, &|_| {});
                assert_eq!(f.non_finite_count(), 0, "{p} {w}x{h}");
                assert_eq!(f.len(), (w * h) as usize);
            }
        }
    }
}

#[test]
fn settings_defaults_are_valid() {
    let s = Settings::default();
    assert!(s.max_steps > 0 && s.lipschitz && s.relaxation == 1.0);
}

macro_rules! per_precision {
    ($($name:ident),*) => {
        mod f32_suite { $(#[test] fn $name() { super::$name::<f32>() })* }
        mod f64_suite { $(#[test] fn $name() { super::$name::<f64>() })* }
    };
}

per_precision!(
    sphere_hit_distance_and_normal,
    checker_alternates,
    union_takes_nearer_material,
    twist_of_rate_zero_equals_child
);

#[test]
fn random_scenes_are_valid_and_render_finite() {
    for seed in 0..40 {
        let scene = sdfmarch::testing::random::random_scene(seed, 4);
        scene
            .validate()
            .unwrap_or_else(|e| panic!("random scene {seed} is invalid: {e}"));
        let f = cpu::render(&scene, 23, 17, Precision::F32, &|_| {});
        assert_eq!(f.non_finite_count(), 0, "random scene {seed}");
        // The RON text of a random scene reads back to the same scene.
        assert_eq!(
            Scene::from_ron_str(&scene.to_ron(), "random").unwrap(),
            scene,
            "seed {seed}"
        );
    }
}

#[test]
fn single_feature_scenes_are_valid_and_show_their_feature() {
    for (name, scene) in sdfmarch::testing::catalog::single_feature_scenes() {
        scene.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
        let f = cpu::render(&scene, 31, 23, Precision::F32, &|_| {});
        let [hit, ..] = f.outcome_counts();
        assert!(hit > 20, "{name}: only {hit} pixels hit");
        assert_eq!(f.non_finite_count(), 0, "{name}");
    }
}
