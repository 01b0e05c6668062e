//! The oracle's own checks: its sampled first surfaces against exact ray intersections, its
//! spacing against a three times finer one, its shading against the CPU reference where both
//! must agree, the generator's coverage of the grammar, and every shipped scene against it on
//! the CPU reference (`tests/relations.rs` runs the shipped scenes on Vulkan and through the
//! relations).

use std::collections::BTreeSet;

use glam::DVec3;
use rayon::prelude::*;
use sdfmarch::Precision;
use sdfmarch::frame::Outcome;
use sdfmarch::oracle::analytic::Analytic;
use sdfmarch::oracle::generate::{Kind, Profile, kind_pairs, material, rng as oracle_rng};
use sdfmarch::oracle::scenes::random_scene;
use sdfmarch::oracle::{Oracle, OracleImage};
use sdfmarch::render::VulkanSettings;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Node, Scene};

mod common;
mod oracle_support;
use oracle_support::*;

/// Rays out of steps allowed in a shipped scene (share of the pixels): `extreme/grazing_plane`
/// is built to spend the step budget near its horizon (2.1 % of the pixels at 48 × 36,
/// docs/stability.md); every other shipped scene has none.
const SHIPPED_STEPS_SHARE: f64 = 0.03;

/// A random scene of analytic primitives: spheres, sharp boxes and planes under unions,
/// translations and materials.
fn analytic_scene(seed: u64) -> Scene {
    let mut rng = oracle_rng(seed);
    let mut kids = Vec::new();
    for _ in 0..rng.int(1, 6) {
        let n = match rng.int(0, 2) {
            0 => sphere(rng.range(0.1, 0.8)),
            1 => cuboid(rng.vec(0.05, 0.6)),
            _ => sphere(rng.range(0.2, 0.5)).translate(rng.vec(-0.3, 0.3)),
        };
        let n = n.translate(rng.vec(-1.0, 1.0)).material(material(&mut rng));
        kids.push(if rng.chance(0.3) { union([n]) } else { n });
    }
    if rng.chance(0.5) {
        kids.push(plane([0.0, 1.0, 0.0], rng.range(0.8, 1.5)).material(material(&mut rng)));
    }
    let eye = rng.unit_vec() * rng.range(3.0, 5.0) + DVec3::new(0.0, 1.5, 0.0);
    Scene::new(union(kids)).with_camera(eye, rng.vec(-0.3, 0.3), rng.range(35.0, 60.0))
}

/// Sampled against exact: every pixel of 24 analytic scenes has the same hit state, material
/// and depth within the bisection bracket plus 1e-9 relative (where the exact entry is a chord
/// longer than the spacing; a shorter chord may be stepped over and is counted), and the normal
/// within 1e-5.
#[test]
fn sampled_surfaces_match_exact_intersections() {
    let results: Vec<(usize, usize, f64, f64)> = (0..24u64)
        .into_par_iter()
        .map(|seed| {
            let scene = analytic_scene(seed);
            let exact = Analytic::of(&scene).expect("an analytic scene");
            let oracle = Oracle::new(&scene).unwrap();
            let image = oracle.render(W, H, false);
            let rays = oracle.rays(W, H);
            let (mut pixels, mut grazing, mut depth, mut normal) = (0, 0, 0.0f64, 0.0f64);
            for y in 0..H {
                for x in 0..W {
                    let dir = rays.dir(x, y);
                    let want = exact.first_hit(scene.camera.eye, dir);
                    let got = image.at(x, y).hit;
                    pixels += 1;
                    match (want, got) {
                        (None, None) => {}
                        (Some(w), Some(g)) if g.t > w.t + g.bracket + 1e-9 * w.t.max(1.0) => {
                            // The first excursion was stepped over: only a chord shorter than
                            // the spacing can be.
                            let chord = chord_length(&oracle, scene.camera.eye, dir, w.t);
                            let h = oracle.spacing().at(w.t);
                            assert!(chord < h, "seed {seed} ({x}, {y}): stepped over a chord of {chord:.3e} at {} (spacing {h:.3e}) to {}", w.t, g.t);
                            grazing += 1;
                        }
                        (Some(w), Some(g)) => {
                            let err = (w.t - g.t).abs();
                            let tol = g.bracket + 1e-9 * w.t.max(1.0);
                            assert!(err <= tol, "seed {seed} ({x}, {y}): t {} vs exact {} (Δ {err:.3e} > {tol:.3e})", g.t, w.t);
                            depth = depth.max(err);
                            let m = oracle.material(g.material);
                            assert_eq!(m, &w.material, "seed {seed} ({x}, {y}): material");
                            if w.t > 0.0 {
                                let dn = (g.normal - w.normal).length();
                                // Normals at box edges are ill-defined: skip within 1e-6 of one.
                                if dn > 1e-5 {
                                    let edge = scene_is_at_edge(&oracle, g.point);
                                    assert!(edge, "seed {seed} ({x}, {y}): normal {} vs {} (|Δ| {dn:.3e})", g.normal, w.normal);
                                } else {
                                    normal = normal.max(dn);
                                }
                            }
                        }
                        (Some(w), None) => {
                            let chord = chord_length(&oracle, scene.camera.eye, dir, w.t);
                            let h = oracle.spacing().at(w.t);
                            assert!(chord < h, "seed {seed} ({x}, {y}): missed a chord of {chord:.3e} (spacing {h:.3e})");
                            grazing += 1;
                        }
                        (None, Some(g)) => panic!("seed {seed} ({x}, {y}): a surface at {} the exact intersection does not have", g.t),
                    }
                }
            }
            (pixels, grazing, depth, normal)
        })
        .collect();
    let pixels: usize = results.iter().map(|r| r.0).sum();
    let grazing: usize = results.iter().map(|r| r.1).sum();
    let depth = results.iter().map(|r| r.2).fold(0.0, f64::max);
    let normal = results.iter().map(|r| r.3).fold(0.0, f64::max);
    eprintln!(
        "{pixels} pixels: {grazing} chords shorter than the spacing stepped over, largest depth error {depth:.2e}, largest normal error {normal:.2e}"
    );
    assert!(
        grazing * 1000 <= pixels,
        "{grazing} of {pixels} pixels missed grazing chords"
    );
}

/// True when p lies within 1e-6 of an edge or corner of the field (two different gradients
/// around it).
fn scene_is_at_edge(oracle: &Oracle, p: DVec3) -> bool {
    let e = 1e-6 * p.length().max(1.0);
    let g0 = oracle.gradient(p).normalize();
    [
        DVec3::X,
        DVec3::Y,
        DVec3::Z,
        -DVec3::X,
        -DVec3::Y,
        -DVec3::Z,
    ]
    .iter()
    .any(|d| (oracle.gradient(p + *d * 4.0 * e).normalize() - g0).length() > 1e-5)
}

/// Length of the ray's excursion inside solids from distance t on (dense samples).
fn chord_length(oracle: &Oracle, ro: DVec3, rd: DVec3, t: f64) -> f64 {
    let step = oracle.spacing().at(t) * 1e-3;
    let mut s = t;
    while oracle.field().d(ro + rd * (s + step)) <= 0.0 {
        s += step;
    }
    s - t + step
}

/// The number of pixels two oracle images disagree on (hit state, or depth beyond both
/// brackets and 1e-7 relative).
fn disagreements(a: &OracleImage, b: &OracleImage) -> usize {
    a.pixels
        .iter()
        .zip(&b.pixels)
        .filter(|(p, q)| match (p.hit, q.hit) {
            (None, None) => false,
            (Some(h), Some(k)) => (h.t - k.t).abs() > h.bracket + k.bracket + 1e-7 * h.t,
            _ => true,
        })
        .count()
}

/// The spacing is fine enough: over the CI seed set a three times finer spacing changes at
/// most 0.1 % of the pixels (an excursion into a solid shorter than the default spacing but
/// longer than the fine one; docs/correctness.md).
#[test]
fn a_finer_spacing_changes_almost_nothing() {
    let changed: Vec<(u64, usize)> = (0..12u64)
        .into_par_iter()
        .map(|seed| {
            let s = scene(seed);
            let coarse = Oracle::new(&s).unwrap();
            let fine = coarse
                .clone()
                .with_spacing(coarse.spacing().scaled(1.0 / 3.0));
            let (w, h) = (32, 24);
            (
                seed,
                disagreements(&coarse.render(w, h, false), &fine.render(w, h, false)),
            )
        })
        .collect();
    let total: usize = changed.iter().map(|c| c.1).sum();
    eprintln!("pixels changed by a 3× finer spacing, per seed: {changed:?}");
    assert!(total * 1000 <= 12 * 32 * 24, "{changed:?}");
}

/// The oracle's shading is the documented model: on scenes of exact primitives without warps
/// (L = 1), no soft shadows (sampled differently by design), at every pixel where both hit the
/// same material (4-neighbours too), the oracle's colour of the CPU reference's own hit point
/// (its stop, up to ε before the surface: the geometry is judged elsewhere) with the central
/// differences of the CPU's offset there (near a crease they straddle the other surface in both)
/// — or, where the CPU's hit is exact (`MarchEnd::exact`: shaded with its surface's own
/// normal), of 1e-4 of it, the normal's limit — differs from the CPU's colour by at most 1e-5 in linear RGB: the same model, in f64 (the frame
/// holds f32 colours and an f32 depth).
#[test]
fn oracle_shading_matches_the_cpu_reference_on_exact_scenes() {
    let mut worst = 0.0f64;
    for seed in 0..8u64 {
        let mut scene = analytic_scene(seed);
        let mut rng = oracle_rng(seed);
        scene.background = sdfmarch::scene::Background::Gradient {
            top: rng.vec(0.2, 0.8),
            bottom: rng.vec(0.0, 0.3),
        };
        scene.settings.shadows = None;
        let oracle = Oracle::new(&scene).unwrap();
        let image = oracle.render(W, H, true);
        let frame = sdfmarch::cpu::render(&scene, W, H, Precision::F64, &|_| {});
        let materials = scene.analyse().materials.materials;
        // The renderer's own f64 depth: the frame keeps f32, and on an exact hit (the plane,
        // spheres and boxes are intersected in closed form) the central-difference normal near
        // a box edge turns by about the f32 rounding of t over the normal offset.
        let shader = sdfmarch::cpu::Shader::<f64>::new(&scene, &scene.analyse(), W, H);
        let eye = sdfmarch::vec3::V3::of(scene.camera.eye);
        let primary = |x: u32, y: u32| shader.march_primary(eye, shader.ray_dir(x, y));
        let same = |x: u32, y: u32| {
            let i = frame.index(x, y);
            match image.at(x, y).hit {
                None => frame.outcome[i] != Outcome::Hit,
                Some(h) => {
                    frame.outcome[i] == Outcome::Hit
                        && materials.get(frame.material[i] as usize)
                            == Some(oracle.material(h.material))
                }
            }
        };
        for y in 1..H - 1 {
            for x in 1..W - 1 {
                if ![(x, y), (x - 1, y), (x + 1, y), (x, y - 1), (x, y + 1)]
                    .iter()
                    .all(|&(a, b)| same(a, b))
                {
                    continue;
                }
                let i = frame.index(x, y);
                let px = image.at(x, y);
                let c = match px.hit {
                    None => px.rgb.unwrap(),
                    Some(h) => {
                        let m = primary(x, y);
                        let t = m.t;
                        assert!((t - f64::from(frame.depth[i])).abs() <= 1e-6 * t);
                        let p = scene.camera.eye + px.dir * t;
                        let st = &scene.settings;
                        // An exact hit is shaded with its surface's own normal: the limit of
                        // the oracle's differences (an offset of 1e-4 of the renderer's, which
                        // f64 resolves to ~1e-9).
                        let e = st
                            .normal_epsilon
                            .max(st.hit_epsilon_floor.max(st.hit_epsilon * t))
                            * if m.exact.is_some() { 1e-4 } else { 1.0 };
                        let n = sdfmarch::oracle::trace::gradient(oracle.field(), p, e).normalize();
                        let (field, spacing) = (oracle.field(), oracle.spacing());
                        sdfmarch::oracle::shade::surface(
                            &scene, field, spacing, p, n, px.dir, h.material, t,
                        )
                    }
                };
                let f = frame.color[i];
                let d = (c - DVec3::new(f[0].into(), f[1].into(), f[2].into()))
                    .abs()
                    .max_element();
                assert!(
                    d <= 1e-5,
                    "seed {seed} ({x}, {y}): oracle {c} vs cpu {f:?} (|Δ| {d:.2e})"
                );
                worst = worst.max(d);
            }
        }
    }
    eprintln!("largest colour difference on agreeing pixels: {worst:.2e}");
}

/// Every node kind at every position: as the root, and as a child of every kind that has
/// children (operators and wrappers), over the first 982 seeds (even seeds force each pair in turn).
#[test]
fn the_generator_covers_the_grammar() {
    let mut roots = BTreeSet::new();
    let mut pairs = BTreeSet::new();
    fn walk(n: &Node, pairs: &mut BTreeSet<(Kind, Kind)>) {
        for (_, c) in n.children() {
            pairs.insert((Kind::of(n), Kind::of(c)));
            walk(c, pairs);
        }
    }
    let generated: Vec<(Scene, bool)> = (0..(2 * kind_pairs().len() + 200) as u64)
        .into_par_iter()
        .map(|seed| {
            let (s, framing) = random_scene(seed, &Profile::default());
            (s, framing.scale != 1.0 || framing.offset != DVec3::ZERO)
        })
        .collect();
    for (s, _) in &generated {
        roots.insert(Kind::of(&s.root));
        walk(&s.root, &mut pairs);
    }
    let scaled = generated.iter().filter(|g| g.1).count();
    let missing_roots: Vec<Kind> = Kind::ALL
        .iter()
        .copied()
        .filter(|k| !roots.contains(k))
        .collect();
    assert!(
        missing_roots.is_empty(),
        "kinds never at the root: {missing_roots:?}"
    );
    let parents: Vec<Kind> = Kind::ALL
        .iter()
        .copied()
        .filter(|k| !k.is_primitive())
        .collect();
    // Not valid or not decided exactly: a twist or bend of a plane is refused (unbounded across
    // its axis); the oracle takes the union of a repeated plane's copies only near the point
    // (oracle::Field::is_approximate), so the generator keeps planes out of repetitions.
    let excluded = [
        (Kind::Twist, Kind::Plane),
        (Kind::Bend, Kind::Plane),
        (Kind::Repeat, Kind::Plane),
    ];
    let mut missing = Vec::new();
    for p in &parents {
        for c in Kind::ALL {
            if !pairs.contains(&(*p, c)) && !excluded.contains(&(*p, c)) {
                missing.push((*p, c));
            }
        }
    }
    assert!(
        missing.is_empty(),
        "{} (parent, child) pairs never generated: {missing:?}",
        missing.len()
    );
    assert!(scaled > 100, "only {scaled} scenes moved far or scaled");
}

/// Every shipped scene (`scenes/`, `scenes/stiff/`, `scenes/extreme/`) passes the oracle on the
/// CPU reference in f32 and f64, with up to [`SHIPPED_STEPS_SHARE`] of the pixels out of steps.
#[test]
fn shipped_scenes_pass_the_oracle_on_the_cpu() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut all = common::scenes_in(&root);
    all.extend(common::scenes_in(&root.join("stiff")));
    all.extend(common::scenes_in(&root.join("extreme")));
    let failures: Vec<String> = all
        .par_iter()
        .flat_map_iter(|(name, scene)| {
            let oracle = Oracle::new(scene).unwrap();
            let image = oracle.render(W, H, false);
            [Precision::F32, Precision::F64]
                .into_iter()
                .filter_map(move |p| {
                    let b = Backend::Cpu(p);
                    let f = render(None, b, scene, W, H, &VulkanSettings::default()).unwrap();
                    let r = judge(&oracle, &image, &f, b);
                    let steps = (r.pixels as f64 * SHIPPED_STEPS_SHARE) as usize;
                    (!r.passes(steps)).then(|| format!("{name} {b}: {r}"))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The oracle's repetition is the union of its copies in value, not only in sign (a smooth blend
/// above turns its value into surface: the oracle fault of
/// `tests/oracle-regressions/oracle-repeat-value-under-smooth-union-seed-10011.ron`): at 2000
/// points around counted repetitions of off-centre, wide and asymmetric children, the field of
/// the repetition equals the field of the explicit union of its copies.
#[test]
fn the_oracles_repetition_is_the_union_of_its_copies_in_value() {
    let mut rng = oracle_rng(77);
    for case in 0..20 {
        let child = match case % 4 {
            0 => sphere(rng.range(0.1, 0.9)).translate(rng.vec(-0.5, 0.5)),
            1 => cuboid(rng.vec(0.1, 0.8)).rotate(rng.unit_vec(), rng.range(0.0, 90.0)),
            2 => torus(rng.range(0.3, 0.7), 0.1).translate(rng.vec(-0.3, 0.3)),
            _ => capsule(0.2, rng.range(0.2, 0.9)).rotate(rng.unit_vec(), 45.0),
        };
        let period = DVec3::new(rng.range(0.5, 1.5), 0.0, rng.range(0.5, 1.5));
        let count = [rng.int(1, 4), 1, rng.int(1, 4)];
        let repeat = child.clone().repeat_n(period, count);
        let half = |i: usize| f64::from(count[i] - 1) * 0.5;
        let mut copies = Vec::new();
        for z in 0..count[2] {
            for x in 0..count[0] {
                let k = DVec3::new(f64::from(x) - half(0), 0.0, f64::from(z) - half(2));
                copies.push(child.clone().translate(period * k));
            }
        }
        let (a, b) = (
            sdfmarch::oracle::Field::new(&repeat),
            sdfmarch::oracle::Field::new(&union(copies)),
        );
        for _ in 0..100 {
            let p = rng.vec(-3.0, 3.0);
            let (da, db) = (a.d(p), b.d(p));
            assert!(
                (da - db).abs() <= 1e-12 * (1.0 + db.abs()),
                "case {case} at {p}: repetition {da} against its copies {db}"
            );
        }
    }
}

/// The scene-aware march (`src/plan/march.rs`) is at least as close to the oracle as the naive
/// one on the seed and the bench's wall of 16 spheres (exact intersections: fewer near misses,
/// smaller depth errors), on the CPU reference and on Vulkan (`--kernel naive` on both), and
/// neither draws a wrong pixel.
#[test]
fn the_scene_aware_march_is_at_least_as_close_to_the_oracle_as_the_naive_one() {
    use sdfmarch::plan::march::Algorithm;
    use sdfmarch::render::Variant;
    let vk = common::renderer();
    let scenes = [
        ("seed", Scene::seed()),
        (
            "scaled-16",
            sdfmarch::report::bench::scaled_scene(16).unwrap(),
        ),
    ];
    for (name, scene) in scenes {
        let oracle = Oracle::new(&scene).unwrap();
        let image = oracle.render(W, H, false);
        let b = Backend::Cpu(Precision::F32);
        let cpu = |a| sdfmarch::cpu::render_with(&scene, W, H, Precision::F32, a, &|_| {});
        let gpu = |variant| {
            let s = VulkanSettings {
                variant,
                ..VulkanSettings::default()
            };
            vk.render(&scene, W, H, &s, &mut |_, _| {}).unwrap().frame
        };
        let naive = judge(&oracle, &image, &cpu(Algorithm::Naive), b);
        let aware = judge(&oracle, &image, &cpu(Algorithm::SceneAware), b);
        let gpu_naive = judge(&oracle, &image, &gpu(Variant::Naive), b);
        let gpu_aware = judge(&oracle, &image, &gpu(Variant::Specialised), b);
        println!("{name}: naive {naive}{name}: scene-aware {aware}");
        for (what, r) in [
            ("cpu naive", &naive),
            ("cpu scene-aware", &aware),
            ("vulkan naive", &gpu_naive),
            ("vulkan scene-aware", &gpu_aware),
        ] {
            assert!(passes(r), "{name} {what}: {r}");
        }
        assert!(
            aware.agree >= naive.agree,
            "{name}: {aware} against {naive}"
        );
        assert!(
            aware.max_depth_error <= naive.max_depth_error,
            "{name}: {aware} against {naive}"
        );
        assert!(
            gpu_aware.agree >= gpu_naive.agree,
            "{name}: {gpu_aware} against {gpu_naive}"
        );
    }
}

/// The oracle's tolerance holds a renderer's divisor to its own Lipschitz bound of the scene
/// ([`check::Tolerance::of`]): a frame of hits a step from the camera, from a renderer whose
/// divisor is 10³⁰ (what the scene analysis once made of 40 nested twists of a unit sphere), is
/// wrong in every pixel, and a divisor the scene needs still excuses the stops it makes.
#[test]
fn a_divisor_far_above_the_scenes_own_bound_excuses_nothing_more() {
    use sdfmarch::frame::Frame;
    use sdfmarch::oracle::check::{self, LIPSCHITZ_SLACK, Tolerance};
    let mut n = sphere(1.0);
    for _ in 0..40 {
        n = n.twist(sdfmarch::Axis::Y, 0.001);
    }
    let scene = Scene::new(n).with_camera([0.0, 3.0, -12.0], [0.0, 0.0, 0.0], 50.0);
    let own = sdfmarch::oracle::field::lipschitz_bound(&scene.root);
    assert!((1.0..1.1).contains(&own), "the oracle's own bound {own}");
    let oracle = Oracle::new(&scene).unwrap();
    let (w, h) = (40, 30);
    let image = oracle.render(w, h, false);
    let mut fill = Frame::new(w, h);
    for i in 0..fill.len() {
        fill.outcome[i] = Outcome::Hit;
        fill.depth[i] = 0.05;
        fill.color[i] = [0.5, 0.5, 0.5, 1.0];
    }
    let materials = &scene.analyse().materials.materials;
    let held = |lipschitz: f64| {
        let mut s = Tolerance::of(&scene, f64::from(f32::EPSILON));
        s.lipschitz = lipschitz.min(LIPSCHITZ_SLACK * own);
        s
    };
    assert_eq!(
        Tolerance::of(&scene, f64::from(f32::EPSILON)).lipschitz,
        scene.analyse().lipschitz(),
        "the analysis's bound of this scene is within the slack"
    );
    let judge =
        |lipschitz: f64| check::against(&oracle, &image, &fill, materials, &held(lipschitz));
    let inflated = judge(1e30);
    assert_eq!(inflated.near_miss, 0, "{inflated}");
    assert_eq!(inflated.failures.len(), fill.len(), "{inflated}");
    // Within the slack, the divisor is the renderer's to choose: a stop 6·ε short of the
    // sphere at the centre pixel passes at L = 4 · own (and at 10³⁰, held to that), and is a
    // phantom at L = 1.
    let (cx, cy) = (w / 2, h / 2);
    let hit = image
        .at(cx, cy)
        .hit
        .expect("the centre ray meets the sphere");
    // (The other rays of this frame miss; only the centre pixel's verdict is read.)
    let mut short = Frame::new(w, h);
    let i = short.index(cx, cy);
    let eps = oracle.stop_epsilon(hit.t, scene.camera.eye, f64::from(f32::EPSILON));
    short.outcome[i] = Outcome::Hit;
    short.depth[i] = (hit.t - 6.0 * eps) as f32;
    short.color[i] = [0.5, 0.5, 0.5, 1.0];
    short.material[i] = 0;
    let wrong = |lipschitz: f64| {
        check::against(&oracle, &image, &short, materials, &held(lipschitz))
            .failures
            .iter()
            .filter(|f| (f.x, f.y) == (cx, cy))
            .count()
    };
    assert_eq!(wrong(LIPSCHITZ_SLACK * own), 0);
    assert_eq!(wrong(1e30), 0);
    assert_eq!(wrong(1.0), 1);
}
