//! Over-relaxation (ω > 1) must not change what a ray hits: the geometry of a relaxed render
//! equals that of plain sphere tracing (ω = 1) within the marcher's epsilon, with culling on or
//! off, in f32 and f64, on the CPU reference and on lavapipe.
//!
//! Regression (issue 14): with culling on, a primary ray is marched only until it leaves the
//! scene's bounds, and a relaxed step that passed that limit ended the ray as a miss before the
//! relaxation's fallback could take the step back, so compact objects vanished (a unit sphere seen
//! from 5 units: 0 hit pixels at ω 1.8 against 560 at ω 1; a thin plate: 0 at ω 1.8).

use sdfmarch::frame::Frame;
use sdfmarch::frame::diff::diff;
use sdfmarch::render::VulkanSettings;
use sdfmarch::scene::builder::{cuboid, sphere};
use sdfmarch::scene::{Light, Scene};
use sdfmarch::{Precision, cpu};

mod common;

const OMEGAS: [f64; 4] = [1.2, 1.5, 1.8, 1.95];

/// The issue's minimal scenes: a unit sphere seen from 5 units and a thin plate seen from above
/// at an angle, each the whole scene (so its bounds end every primary ray close behind it).
fn minimal_scenes() -> Vec<(String, Scene)> {
    let light = Light::Point {
        position: glam::DVec3::new(-4.0, 7.0, -6.0),
        color: glam::DVec3::ONE,
        intensity: 1.0,
    };
    let unit_sphere = Scene::new(sphere(1.0))
        .with_camera([0.0, 0.0, -5.0], [0.0, 0.0, 0.0], 40.0)
        .add_light(light.clone());
    let plate = Scene::new(cuboid([1.0, 0.01, 1.0]))
        .with_camera([0.0, 1.5, -4.0], [0.0, 0.0, 0.0], 40.0)
        .add_light(light);
    vec![
        ("unit-sphere".to_string(), unit_sphere),
        ("thin-plate".to_string(), plate),
    ]
}

fn with(scene: &Scene, relaxation: f64, culling: bool) -> Scene {
    let mut s = scene.clone();
    s.settings.relaxation = relaxation;
    s.settings.culling = culling;
    s
}

/// The oracle's verdicts (docs/correctness.md) on the two frames: per pixel whether either stop
/// is excused (a near miss — a ray that passed within its tolerance of a surface it does not
/// cross first — or a material edge), and the pixels where either is wrong, with what the oracle
/// says there.
fn judged(truth: &Truth, scene: &Scene, plain: &Frame, relaxed: &Frame) -> (Vec<bool>, Vec<Wrong>) {
    use sdfmarch::oracle::{Oracle, check};
    let (oracle, image) = truth.get_or_init(|| {
        let oracle = Oracle::new(scene).expect("a valid scene");
        let image = oracle.render(plain.width, plain.height, false);
        (oracle, image)
    });
    let a = scene.analyse();
    let tol = check::Tolerance::of(scene, f64::from(f32::EPSILON));
    let materials = &a.materials.materials;
    let p = check::against(oracle, image, plain, materials, &tol);
    let r = check::against(oracle, image, relaxed, materials, &tol);
    let excused = p.excused.iter().zip(&r.excused).map(|(a, b)| *a || *b);
    let wrong = [("ω = 1", &p), ("relaxed", &r)]
        .iter()
        .flat_map(|(which, rep)| rep.failures.iter().map(move |f| (f.x, f.y, *which, *f)))
        .collect();
    (excused.collect(), wrong)
}

/// The oracle of a scene and its image at the test's size, made the first time a frame of the
/// scene needs judging: neither depends on ω or culling, which are all that differ between the
/// frames judged against it.
type Truth = std::cell::OnceCell<(sdfmarch::oracle::Oracle, sdfmarch::oracle::OracleImage)>;

/// A pixel the oracle finds wrong: column, row, which frame, the verdict.
type Wrong = (u32, u32, &'static str, sdfmarch::oracle::check::PixelIssue);

/// Checks that `relaxed` shows the geometry of `plain` (the same scene at ω = 1):
/// - hit/miss and material differ at no more than 2 pixels (0.1 % at these sizes) that the
///   oracle does not excuse, each next to an edge: at a silhouette a grazing ray passes within
///   the epsilon of the surface, and plain tracing converges there while relaxed samples may
///   step past (measured: at most 1 such pixel over every scene, ω and precision below). Where
///   the plan intersects a shape exactly at ω = 1, a grazing ray within the epsilon of it is a
///   miss there and a hit for the relaxed march, which stops in that band, and at an occlusion
///   edge the exact sphere and the marched floor behind it meet: the oracle calls such a stop a
///   near miss or a material edge (measured: 4 pixels on `primitives`, 6 on the seed at ω 1.2);
///   those are not counted with the 2, but together with the next item they stay under 1 % of
///   the pixels;
/// - where both hit, the depths differ by at most 4 epsilons (`max(floor, rel · t)` of the
///   settings), or else the oracle finds both stops right. Two marches stop inside the band
///   where the distance is below the epsilon, which a ray crossing a surface at angle θ to its
///   normal traverses over `eps / cos θ` (measured between two marches: at most 1.64 epsilons).
///   But at ω = 1 the scene-aware plan (`plan::march`) intersects a top sphere, box or plane
///   exactly, while a relaxed march (which that plan leaves naive) stops up to `eps / cos θ`
///   before it: near a silhouette that is more than 4 epsilons (measured: 4.75 on the unit
///   sphere). Such a pixel passes when the oracle judges neither frame wrong there (its band
///   `stop radius / |slope|` is exactly the grazing allowance); a relaxed march that hit another
///   surface or passed through one would be wrong for it;
/// - except where a ray grazes a surface within the epsilon and stops there in one march but
///   passes on to the surface behind in the other, which the oracle calls a near miss: such
///   pixels count with the excused ones above (measured: 1, random-22 at ω 1.2, once its
///   twist's far field took the distance to its box).
fn assert_same_geometry(name: &str, truth: &Truth, plain: &Frame, relaxed: &Frame, scene: &Scene) {
    let d = diff(plain, relaxed, f32::INFINITY).unwrap();
    let s = &scene.settings;
    let eps_at = |t: f64| s.hit_epsilon_floor.max(s.hit_epsilon * t);
    // Both hit, depths apart: judged by the oracle (computed only when needed).
    let far_apart = |i: usize| {
        let t = f64::from(plain.depth[i]);
        plain.is_hit(i)
            && relaxed.is_hit(i)
            && (f64::from(relaxed.depth[i]) - t).abs() > 4.0 * eps_at(t)
    };
    let apart: Vec<usize> = (0..plain.len()).filter(|&i| far_apart(i)).collect();
    let (excused, wrong) = if apart.is_empty() && d.flips <= 2 {
        (vec![false; plain.len()], Vec::new())
    } else {
        judged(truth, scene, plain, relaxed)
    };
    // Pixels whose hit state or material differs, or whose depths are apart.
    let flipped = |i: usize| {
        plain.is_hit(i) != relaxed.is_hit(i)
            || (plain.is_hit(i) && plain.material[i] != relaxed.material[i])
    };
    let differing: Vec<usize> = (0..plain.len())
        .filter(|&i| flipped(i) || apart.contains(&i))
        .collect();
    let switches: Vec<usize> = differing.iter().copied().filter(|&i| excused[i]).collect();
    let unexcused = differing
        .iter()
        .filter(|&&i| flipped(i) && !excused[i])
        .count();
    let hits = |f: &Frame| (0..f.len()).filter(|&i| f.is_hit(i)).count();
    assert!(
        unexcused <= 2 && d.flips_off_edge == 0 && switches.len() * 100 <= plain.len(),
        "{name}: relaxed marching changed what {} pixels hit ({unexcused} not excused by the \
         oracle, at most 2; {} not next to an edge, none allowed; {} pixels differing as near \
         misses or material edges the oracle excuses, at most 1 %): {} hit pixels at ω = 1, {} \
         relaxed",
        d.flips,
        d.flips_off_edge,
        switches.len(),
        hits(plain),
        hits(relaxed)
    );
    for &i in apart.iter().filter(|i| !switches.contains(i)) {
        let (x, y) = (i as u32 % plain.width, i as u32 / plain.width);
        let t = f64::from(plain.depth[i]);
        let here: Vec<&Wrong> = wrong.iter().filter(|w| (w.0, w.1) == (x, y)).collect();
        assert!(
            here.is_empty(),
            "{name}: pixel ({x}, {y}) hit at depth {} relaxed against {t} at ω = 1: {:.2} \
             epsilons apart (more than 4), and the oracle finds a stop wrong: {here:?}",
            relaxed.depth[i],
            (f64::from(relaxed.depth[i]) - t).abs() / eps_at(t)
        );
    }
}

#[test]
fn relaxed_marching_hits_what_plain_marching_hits_on_the_cpu() {
    let mut scenes = minimal_scenes();
    scenes.extend(common::example_scenes());
    for (name, s) in sdfmarch::testing::catalog::single_feature_scenes() {
        scenes.push((name.to_string(), s));
    }
    for seed in 0..24 {
        let s = sdfmarch::testing::random::random_scene(seed, 4);
        scenes.push((format!("random-{seed}"), s));
    }
    for (name, scene) in &scenes {
        let truth = Truth::new();
        for p in [Precision::F32, Precision::F64] {
            let plain = cpu::render(&with(scene, 1.0, true), 48, 36, p, &|_| {});
            for culling in [true, false] {
                for omega in OMEGAS {
                    let s = with(scene, omega, culling);
                    let relaxed = cpu::render(&s, 48, 36, p, &|_| {});
                    let what = format!("{name} {p} ω {omega} culling {culling}");
                    assert_same_geometry(&what, &truth, &plain, &relaxed, &s);
                }
            }
        }
    }
}

#[test]
fn relaxed_marching_hits_what_plain_marching_hits_on_lavapipe() {
    let r = common::renderer();
    let mut scenes = minimal_scenes();
    scenes.extend(
        common::example_scenes()
            .into_iter()
            .filter(|(n, _)| n == "seed" || n == "primitives"),
    );
    let settings = VulkanSettings::default();
    let render = |s: &Scene| {
        r.render(s, 48, 36, &settings, &mut |_, _| {})
            .unwrap()
            .frame
    };
    for (name, scene) in &scenes {
        let truth = Truth::new();
        let plain = render(&with(scene, 1.0, true));
        for omega in [1.2, 1.8] {
            let s = with(scene, omega, true);
            let relaxed = render(&s);
            let what = format!("{name} lavapipe ω {omega}");
            assert_same_geometry(&what, &truth, &plain, &relaxed, &s);
            // The kernel marches as the CPU reference does (the backends' own comparison is
            // tests/gpu_vs_cpu.rs): the same pixels hit.
            let reference = cpu::render(&s, 48, 36, Precision::F32, &|_| {});
            let d = diff(&reference, &relaxed, f32::INFINITY).unwrap();
            assert!(
                d.flips == 0,
                "{name} ω {omega}: lavapipe and the CPU reference differ at {} pixels",
                d.flips
            );
        }
    }
    let report = sdfmarch::gpu::teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}
