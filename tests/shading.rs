//! Shading on warped scenes against the oracle's documented lighting model (`oracle::shade`,
//! docs/correctness.md): ambient occlusion and soft shadows read the scene model's field `f`,
//! not the field the march bounds its steps with (a twist's or bend's far field beyond its
//! reach, the Lipschitz division).
//!
//! Regression (issue 16): both renderers took their AO samples on the far field of the twisted
//! column and divided the shadow's penumbra estimate by the scene's Lipschitz bound: against the
//! oracle 7–13 % of the pixels of twisted scenes differed by more than 0.01, at any step count
//! or epsilon, up to 0.122 darker near the column (the seed at 256 × 192).

use glam::DVec3;
use sdfmarch::cpu::Shader;
use sdfmarch::frame::Outcome;
use sdfmarch::oracle::Oracle;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Axis, CheckerAxes, Material, Scene, ShadowSettings};
use sdfmarch::vec3::V3;

/// The scenes: the seed (a twisted column among spheres over a checker floor), a column twisted
/// at rate 3 (Lipschitz bound 1.99) and a bent box over a floor, each with the seed's AO and
/// lights.
fn scenes() -> Vec<(&'static str, Scene)> {
    let floor = || {
        plane([0.0, 1.0, 0.0], 0.0).material(Material::new([0.9, 0.9, 0.9], 8.0, 0.1).with_checker(
            [0.15; 3],
            1.0,
            CheckerAxes::XZ,
        ))
    };
    let seed = Scene::seed();
    let mut twisted = Scene::new(union([
        rounded_box([0.35, 1.2, 0.35], 0.04)
            .twist(Axis::Y, 3.0)
            .translate([0.0, 1.2, 0.0])
            .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5)),
        floor(),
    ]))
    .with_camera([1.5, 1.6, -4.5], [0.0, 0.8, 0.0], 45.0);
    let mut bent = Scene::new(union([
        cuboid([1.0, 0.2, 0.3])
            .bend(0.8)
            .translate([0.0, 0.9, 0.0])
            .material(Material::new([1.0, 0.6, 0.3], 16.0, 0.3)),
        floor(),
    ]))
    .with_camera([0.8, 1.8, -4.0], [0.0, 0.6, 0.0], 45.0);
    for s in [&mut twisted, &mut bent] {
        s.settings.ao = seed.settings.ao.clone();
        s.lights = seed.lights.clone();
    }
    vec![("seed", seed), ("twist-3", twisted), ("bend", bent)]
}

const W: u32 = 96;
const H: u32 = 72;

/// At every pixel the CPU reference (f64) hits, its ambient occlusion at its own hit point, with
/// the oracle's normal there, equals the oracle's to 1e-9: the same formula on the same field.
/// The same sum on the marcher's field ([`Shader::map`], far fields included), what both
/// renderers took before, differs from it by more than 0.01 on every scene (so the scenes do
/// reach the far fields).
#[test]
fn ambient_occlusion_reads_the_scene_models_field() {
    for (name, scene) in scenes() {
        let analysis = scene.analyse();
        assert!(
            analysis.nodes.iter().any(|n| n.reach.is_some()),
            "{name}: a warp with a far field"
        );
        let oracle = Oracle::new(&scene).unwrap();
        let shader = Shader::<f64>::new(&scene, &analysis, W, H);
        let (mut worst, mut checked, mut far_worst) = (0.0f64, 0, 0.0f64);
        for Hit { x, y, p, .. } in hits(&scene, &shader) {
            let pd = DVec3::new(p.x, p.y, p.z);
            let n = oracle.gradient(pd).normalize();
            if !n.is_finite() {
                continue;
            }
            let ours = shader.ambient_occlusion(p, V3::of(n));
            let model = sdfmarch::oracle::shade::ambient_occlusion(&scene, oracle.field(), pd, n);
            let d = (ours - model).abs();
            assert!(
                d <= 1e-9,
                "{name} ({x}, {y}) at {pd}: AO {ours} against the model's {model} \
                 (|Δ| {d:.3e}, at most 1e-9)"
            );
            worst = worst.max(d);
            checked += 1;
            far_worst = far_worst.max((far_field_ao(&scene, &shader, p, V3::of(n)) - model).abs());
        }
        assert!(checked > 500, "{name}: {checked} hit pixels");
        eprintln!(
            "{name}: AO at {checked} hit points, largest |Δ| {worst:.2e} (on the far fields: \
             {far_worst:.3})"
        );
        assert!(
            far_worst > 0.01,
            "{name}: the far fields are not reached ({far_worst})"
        );
    }
}

/// A pixel whose primary ray the CPU reference (f64) hits: where, along which direction, the
/// material and the distance.
struct Hit {
    x: u32,
    y: u32,
    p: V3<f64>,
    rd: V3<f64>,
    mat: u32,
    t: f64,
}

/// Every pixel of the W×H image of `scene` whose primary ray `shader` hits.
fn hits(scene: &Scene, shader: &Shader<f64>) -> Vec<Hit> {
    let eye = V3::of(scene.camera.eye);
    let mut out = Vec::new();
    for y in 0..H {
        for x in 0..W {
            let rd = shader.ray_dir(x, y);
            let m = shader.march_primary(eye, rd);
            if m.outcome == Outcome::Hit {
                let (mat, t) = (m.mat, m.t);
                out.push(Hit {
                    x,
                    y,
                    p: eye + rd * t,
                    rd,
                    mat,
                    t,
                });
            }
        }
    }
    out
}

/// The AO sum of `oracle::shade` on the marcher's field, far fields included.
fn far_field_ao(scene: &Scene, shader: &Shader<f64>, p: V3<f64>, n: V3<f64>) -> f64 {
    let ao = scene.settings.ao.as_ref().unwrap();
    let mut occ = 0.0;
    for i in 1..=ao.samples {
        let h = ao.spacing * f64::from(i);
        occ += (h - shader.map(p + n * h).d) / 2f64.powi(i as i32 - 1);
    }
    (1.0 - ao.strength * occ).clamp(0.0, 1.0)
}

/// The CPU reference's colour at every pixel it hits against the oracle's documented shading
/// (`oracle::shade::surface`) at the same hit point with the same normal (the geometry is
/// judged elsewhere), so that only the lighting model's values differ: the largest difference
/// and the share of the pixels more than 0.01 apart.
fn shading_error(scene: &Scene) -> (usize, f64, f64) {
    let analysis = scene.analyse();
    let oracle = Oracle::new(scene).unwrap();
    let shader = Shader::<f64>::new(scene, &analysis, W, H);
    let (mut n, mut over, mut worst) = (0usize, 0usize, 0.0f64);
    for Hit { p, rd, mat, t, .. } in hits(scene, &shader) {
        let e = scene.settings.normal_epsilon.max(shader.epsilon(t));
        let normal = shader.normal(p, e, -rd);
        let ours = shader.shade(p, normal, rd, mat, t);
        let v = |a: V3<f64>| DVec3::new(a.x, a.y, a.z);
        let (field, spacing) = (oracle.field(), oracle.spacing());
        let model =
            sdfmarch::oracle::shade::surface(scene, field, spacing, v(p), v(normal), v(rd), mat, t);
        let d = (v(ours) - model).abs().max_element();
        n += 1;
        over += usize::from(d > 0.01);
        worst = worst.max(d);
    }
    (n, over as f64 / n.max(1) as f64, worst)
}

/// Whole shading at the renderer's own hit points and normals ([`shading_error`]):
/// - without soft shadows, within 1e-6 of the model at every pixel (AO, diffuse, specular,
///   checker: the same formulas on the same field, in f64; before the AO fix, not: the first
///   test's far-field difference);
/// - with soft shadows (hardness 8), at most 6 % of the pixels more than 0.01 apart (measured:
///   3.9 % on the seed): the oracle takes the penumbra's minimum over dense samples of the
///   shadow ray and is 0 where it enters a solid, a sphere-traced shadow samples it at its step
///   points, on the marcher's field (far fields included, so that no step passes an occluder).
///   This bound is loose: it is not what caught the penumbra divided by the Lipschitz bound.
#[test]
fn shading_of_warped_scenes_is_the_documented_model() {
    let mut report = Vec::new();
    let mut worst_plain = Vec::new();
    let mut shares = Vec::new();
    for (name, mut scene) in scenes() {
        scene.settings.shadows = None;
        let (n, share, worst) = shading_error(&scene);
        report.push(format!(
            "{name} without shadows: {n} pixels, {:.3} % > 0.01, largest {worst:.2e}",
            share * 100.0
        ));
        worst_plain.push((name, worst));
        scene.settings.shadows = Some(ShadowSettings {
            hardness: 8.0,
            max_steps: 64,
        });
        let (n, share, worst) = shading_error(&scene);
        report.push(format!(
            "{name} with shadows: {n} pixels, {:.3} % > 0.01, largest {worst:.2e}",
            share * 100.0
        ));
        shares.push((name, share));
    }
    let text = report.join("\n");
    eprintln!("{text}");
    for (name, worst) in worst_plain {
        assert!(
            worst <= 1e-6,
            "{name} without shadows: |Δ| up to {worst:.3e} (at most 1e-6)\n{text}"
        );
    }
    for (name, share) in shares {
        assert!(
            share <= 0.06,
            "{name} with shadows: more than 6 % of the pixels > 0.01 apart\n{text}"
        );
    }
}
