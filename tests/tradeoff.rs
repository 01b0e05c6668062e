//! The `tradeoff` report: error falls as max steps grow on a scene that needs many steps, the
//! marked Pareto set is exactly the non-dominated set, the reference is converged and cached, and
//! the `sdfmarch tradeoff` command writes its table, CSV, JSON and plots and rejects bad input.
//!
//! GPU tests run on the default Vulkan device (lavapipe here) with validation on and assert a
//! clean teardown. Without a Vulkan driver they fail, saying what to install; they never skip.

use std::path::Path;
use std::process::Output;

use sdfmarch::Precision;
use sdfmarch::frame::Outcome;
use sdfmarch::frame::diff::diff;
use sdfmarch::gpu::teardown;
use sdfmarch::render::{Variant, VulkanRenderer};
use sdfmarch::report::tradeoff::{
    self, Metric, Options, Reference, ReferenceSettings, ReferenceSource, Sweep, SweepAxis,
    Tradeoff, dominates,
};
use sdfmarch::scene::builder::*;
use sdfmarch::scene::{Axis, CheckerAxes, Material, NormalMethod, Scene};

mod common;
use common::output_text as text;
use common::renderer;

/// A scene that needs many steps: a strongly twisted column (rate 3: Lipschitz bound 1.99, so
/// every step is halved) over a checker floor seen from 0.35 above it, so most floor rays graze
/// it and converge slowly. At 97×61 the reference takes 278 steps per pixel on average and up
/// to 1923 near the horizon (the seed scene: 89 and 546).
fn stiff_scene() -> Scene {
    let column = rounded_box([0.35, 1.6, 0.35], 0.04)
        .twist(Axis::Y, 3.0)
        .translate([0.0, 1.6, 0.0])
        .material(Material::new([0.4, 0.7, 1.0], 2.0, 0.5));
    let floor = plane([0.0, 1.0, 0.0], 0.0).material(
        Material::new([0.9, 0.9, 0.9], 8.0, 0.1).with_checker([0.15; 3], 1.0, CheckerAxes::XZ),
    );
    Scene::new(union([column, floor])).with_camera([0.0, 0.35, -6.0], [0.0, 0.9, 0.0], 45.0)
}

fn assert_clean_teardown(r: VulkanRenderer) {
    let report = teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

/// Options of the tests of marching itself: against the converged reference, which shares
/// the plan, so that what is measured is the march's convergence (the oracle's test is
/// `the_error_against_the_oracle_is_split_into_geometry_shading_and_boundaries`).
fn options(w: u32, h: u32, cache: &Path) -> Options {
    Options {
        width: w,
        height: h,
        repeats: 2,
        against: Reference::Converged,
        cache_dir: Some(cache.to_path_buf()),
        ..Options::default()
    }
}

/// Error falls as max steps grow, for the march itself: the configurations run `--kernel naive`
/// (the whole field marched, no exact intersections), since the scene-aware plan intersects the
/// floor exactly and marches only the column's box, so it barely needs the steps (measured:
/// 2.7 % holes at 16 steps, none from 128). The configurations march in f32 with a tight hit epsilon
/// (relative 1e-5, floor 1e-6: ten times the reference's, about as tight as f32 allows at this
/// range), so the step limit is what they lack: below ~1024 steps rays that the reference sees
/// hit run out of steps and show the background (holes). Measured (97×61, lavapipe): RMSE 0.393
/// at 16 steps (44 % holes), 0.114 at 256, 0.042 at 1024 and 2048 (no holes, 0.36 % wrong).
///
/// What is checked, and why it must hold:
/// - holes never increase and mean steps never decrease: the first N steps of a march are the
///   same whatever the limit, so a ray that hits within N steps hits the same way with more;
/// - RMSE and wrong pixels never rise by more than a noise allowance (RMSE +2e-3, wrong +0.2 %
///   of the pixels): only rays that ran out of steps change, and one of them that now hits where
///   the f64 reference grazed past (an f32 rounding at the horizon) is a single wrong pixel;
/// - and the error falls a lot overall: from ≥ 30 % holes at 16 steps to none at 2048, RMSE
///   down by more than 4×.
#[test]
fn error_falls_as_max_steps_grow() {
    let cache = tempfile::tempdir().unwrap();
    let mut scene = stiff_scene();
    scene.settings.hit_epsilon = 1e-5;
    scene.settings.hit_epsilon_floor = 1e-6;
    let steps = vec![16, 32, 64, 128, 256, 512, 1024, 2048];
    let sweep = Sweep {
        max_steps: steps.clone(),
        variant: vec![Variant::Naive],
        grid: vec![SweepAxis::Steps, SweepAxis::Kernel],
        ..Sweep::none()
    };
    let r = renderer();
    let study = tradeoff::run(
        &r,
        &scene,
        "stiff",
        &sweep,
        &Options {
            repeats: 1,
            ..options(97, 61, cache.path())
        },
        &|_| {},
    )
    .unwrap();
    let mut pts: Vec<_> = study
        .points
        .iter()
        .filter(|p| p.config.variant == Variant::Naive)
        .collect();
    pts.sort_by_key(|p| p.config.max_steps);
    let got: Vec<u32> = pts.iter().map(|p| p.config.max_steps).collect();
    assert_eq!(got, steps, "one naive point per step count");
    let rows: Vec<String> = pts
        .iter()
        .map(|p| {
            format!(
                "steps {:>4}: RMSE {:.4e}, wrong {:.3} %, holes {:.3} %, {:.1} steps/px",
                p.config.max_steps,
                p.errors.rmse,
                p.errors.wrong_percent,
                p.errors.hole_percent,
                p.errors.mean_steps
            )
        })
        .collect();
    let table = rows.join("\n");
    for w in pts.windows(2) {
        let (a, b) = (&w[0].errors, &w[1].errors);
        assert!(b.holes <= a.holes, "holes rose:\n{table}");
        assert!(b.mean_steps >= a.mean_steps, "mean steps fell:\n{table}");
        assert!(b.rmse <= a.rmse + 2e-3, "RMSE rose:\n{table}");
        assert!(
            b.wrong_percent <= a.wrong_percent + 0.2,
            "wrong pixels rose:\n{table}"
        );
    }
    let (first, last) = (&pts[0].errors, &pts[pts.len() - 1].errors);
    assert!(
        first.hole_percent >= 30.0,
        "16 steps should leave holes:\n{table}"
    );
    assert_eq!(last.holes, 0, "2048 steps should leave no holes:\n{table}");
    assert!(last.rmse * 4.0 < first.rmse, "{table}");
    assert!(last.wrong_percent < 1.0, "{table}");
    assert_eq!(study.reference.out_of_steps, 0);
    eprintln!("{table}");
    drop(study);
    assert_clean_teardown(r);
}

/// Every point marked on the Pareto front is dominated by no other point, and every unmarked
/// point is dominated by a marked one; the written CSV, JSON, PNG and SVG say the same. The
/// sweep mixes every axis: steps × relaxation as a grid, the rest one at a time.
#[test]
fn marked_pareto_set_is_non_dominated_and_outputs_agree() {
    let cache = tempfile::tempdir().unwrap();
    let scene = stiff_scene();
    let sweep = Sweep {
        max_steps: vec![16, 64, 256],
        relaxation: vec![1.0, 1.5],
        hit_epsilon: vec![2e-3],
        lipschitz: vec![false],
        normals: vec![NormalMethod::Tetrahedron],
        ao_samples: vec![0, 2],
        precision: vec![Precision::F64],
        variant: vec![sdfmarch::codegen::Variant::AllFeatures],
        grid: vec![SweepAxis::Steps, SweepAxis::Relaxation],
    };
    let r = renderer();
    let study = tradeoff::run(
        &r,
        &scene,
        "stiff",
        &sweep,
        &options(41, 29, cache.path()),
        &|_| {},
    )
    .unwrap();
    // 3 × 2 grid (the baseline among them) + 7 one-at-a-time.
    assert_eq!(study.points.len(), 13, "{}", study.table());
    check_front(&study, Metric::Rmse);
    assert!(study.points.windows(2).all(|w| w[0].gpu_ms <= w[1].gpu_ms));
    assert!(
        study
            .points
            .iter()
            .all(|p| p.gpu_ms_runs.len() == 2 && p.gpu_ms > 0.0)
    );
    assert_eq!(study.points.iter().filter(|p| p.baseline).count(), 1);

    // The front of another metric is non-dominated too.
    let mut by_holes = study.clone();
    tradeoff::mark_pareto(&mut by_holes.points, Metric::Holes);
    check_front(&by_holes, Metric::Holes);

    // The same data in every output.
    let dir = tempfile::tempdir().unwrap();
    let written = study.write_all(&dir.path().join("t")).unwrap();
    assert_eq!(written.len(), 4);
    let csv = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 1 + study.points.len());
    assert!(lines[0].starts_with("label,baseline,pareto,max_steps"));
    // The pareto column is the third field; labels with commas are quoted.
    let marked = lines[1..].iter().filter(|l| field(l, 2) == "true").count();
    assert_eq!(marked, study.front().count());
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("t.json")).unwrap()).unwrap();
    let jp = json["points"].as_array().unwrap();
    assert_eq!(jp.len(), study.points.len());
    for (j, p) in jp.iter().zip(&study.points) {
        assert_eq!(j["pareto"].as_bool(), Some(p.pareto));
        assert_eq!(
            j["config"]["max_steps"].as_u64(),
            Some(u64::from(p.config.max_steps))
        );
        // serde_json parses floats to within an ulp or so.
        let rmse = j["errors"]["rmse"].as_f64().unwrap();
        assert!((rmse - p.errors.rmse).abs() <= 1e-12 * p.errors.rmse.max(1e-300));
    }
    assert_eq!(json["timer"], "tile_timestamp_sum");
    let png = image::open(dir.path().join("t.png")).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), (1000, 640));
    // The front is drawn in pure red.
    assert!(
        png.pixels().any(|p| p.0 == [255, 0, 0]),
        "no red front in the PNG"
    );
    let svg = std::fs::read_to_string(dir.path().join("t.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(svg.contains("Pareto front") && svg.contains("GPU time"));
    for p in study.front() {
        assert!(
            svg.contains(&p.label.replace('&', "&amp;")),
            "front label {}",
            p.label
        );
    }
    drop(study);
    drop(by_holes);
    assert_clean_teardown(r);
}

/// The `i`-th CSV field of a line (double-quoted fields may hold commas).
fn field(line: &str, i: usize) -> String {
    let mut fields = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    for c in line.chars() {
        match c {
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(std::mem::take(&mut cur)),
            c => cur.push(c),
        }
    }
    fields.push(cur);
    fields[i].clone()
}

fn check_front(study: &Tradeoff, metric: Metric) {
    let xy = |p: &tradeoff::Point| (p.gpu_ms, metric.of(&p.errors));
    assert!(study.front().count() >= 1);
    for p in &study.points {
        let dominated_by: Vec<&str> = study
            .points
            .iter()
            .filter(|q| dominates(xy(q), xy(p)))
            .map(|q| q.label.as_str())
            .collect();
        if p.pareto {
            assert!(
                dominated_by.is_empty(),
                "front point '{}' is dominated by {dominated_by:?}\n{}",
                p.label,
                study.table()
            );
        } else {
            assert!(
                study.front().any(|q| dominates(xy(q), xy(p))),
                "'{}' is off the front but no front point dominates it\n{}",
                p.label,
                study.table()
            );
        }
    }
}

/// The reference is converged. Steps: no reference ray runs out of its 16384 steps, and doubling
/// them changes no pixel at all (bound: 0, because a march that ends before the limit is the
/// same march with a higher limit). Epsilon: a 10× tighter hit epsilon (1e-7, floor 1e-8)
/// moves hit points by less than 1e-6 · t; only a pixel where that crosses a discontinuity (a
/// silhouette, or a checker cell edge on the grazing floor) could change by more than 1e-3.
/// Bound: at most 0.1 % of the pixels change by more than 1e-3 and RMSE < 1e-3 (measured at
/// 97×61: no such pixel, largest change 3.7e-4, RMSE 1.4e-5, for both scenes; with the 10×
/// looser 1e-5 the same check changed 0.3 % of the pixels, so the default is 1e-6). Checked on
/// the seed scene and the stiff scene.
#[test]
fn reference_is_converged() {
    for (name, scene) in [("seed", Scene::seed()), ("stiff", stiff_scene())] {
        let r = ReferenceSettings::default();
        let (w, h) = (97, 61);
        let base = tradeoff::render_reference(&scene, w, h, &r, &|_| {}).unwrap();
        assert_eq!(
            base.outcome_counts()[Outcome::MaxSteps as usize],
            0,
            "{name}: reference rays ran out of steps"
        );
        let doubled = ReferenceSettings {
            max_steps: r.max_steps * 2,
            ..r.clone()
        };
        let more = tradeoff::render_reference(&scene, w, h, &doubled, &|_| {}).unwrap();
        let d = diff(&base, &more, 0.0).unwrap();
        assert_eq!(
            d.max_abs,
            0.0,
            "{name}: doubling steps changed {}",
            d.summary()
        );
        assert_eq!(d.flips, 0, "{name}: {}", d.summary());

        let tighter = ReferenceSettings {
            max_steps: r.max_steps * 2,
            hit_epsilon: r.hit_epsilon / 10.0,
            hit_epsilon_floor: r.hit_epsilon_floor / 10.0,
        };
        let tight = tradeoff::render_reference(&scene, w, h, &tighter, &|_| {}).unwrap();
        let d = diff(&base, &tight, 1e-3).unwrap();
        eprintln!("{name}: epsilon / 10: {}", d.summary());
        let changed = d.interior_differ + d.flips;
        assert!(d.percent(changed) <= 0.1, "{name}: {}", d.summary());
        assert!(d.rmse < 1e-3, "{name}: {}", d.summary());
    }
}

/// The reference is computed once and then read from the cache, keyed by scene, size and
/// reference settings; a damaged cache file is recomputed, not trusted.
#[test]
fn reference_is_cached_by_scene_size_and_settings() {
    let dir = tempfile::tempdir().unwrap();
    let scene = stiff_scene();
    let r = ReferenceSettings::default();
    let (a, src) = tradeoff::reference(&scene, 41, 29, &r, Some(dir.path()), &|_| {}).unwrap();
    let file = match src {
        ReferenceSource::Computed {
            cached_to: Some(p), ..
        } => p,
        other => panic!("first call should compute: {other:?}"),
    };
    assert!(file.exists());
    let (b, src) = tradeoff::reference(&scene, 41, 29, &r, Some(dir.path()), &|_| {}).unwrap();
    assert_eq!(src, ReferenceSource::Cached(file.clone()));
    assert_eq!(a, b);
    assert_eq!(
        a,
        tradeoff::render_reference(&scene, 41, 29, &r, &|_| {}).unwrap()
    );

    // Another size, other settings or another scene: another file.
    let (_, src) = tradeoff::reference(&scene, 29, 41, &r, Some(dir.path()), &|_| {}).unwrap();
    assert!(matches!(src, ReferenceSource::Computed { .. }));
    let more = ReferenceSettings {
        max_steps: 20000,
        ..r.clone()
    };
    let (_, src) = tradeoff::reference(&scene, 41, 29, &more, Some(dir.path()), &|_| {}).unwrap();
    assert!(matches!(src, ReferenceSource::Computed { .. }));
    let mut other = scene.clone();
    other.exposure = 2.0;
    let (_, src) = tradeoff::reference(&other, 41, 29, &r, Some(dir.path()), &|_| {}).unwrap();
    assert!(matches!(src, ReferenceSource::Computed { .. }));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 4);

    // A truncated file is recomputed and rewritten.
    let bytes = std::fs::read(&file).unwrap();
    std::fs::write(&file, &bytes[..bytes.len() / 2]).unwrap();
    let (c, src) = tradeoff::reference(&scene, 41, 29, &r, Some(dir.path()), &|_| {}).unwrap();
    assert!(matches!(src, ReferenceSource::Computed { .. }));
    assert_eq!(c, a);
    assert_eq!(std::fs::read(&file).unwrap(), bytes);
}

fn sdfmarch(dir: &Path, cache: &Path, args: &[&str]) -> Output {
    common::run_sdfmarch(dir, args, &[("SDFMARCH_CACHE_DIR", cache.as_os_str())])
}

/// `sdfmarch tradeoff` prints the table with the front marked, writes the four files, caches the
/// reference (the second run says so), and runs clean under validation.
#[test]
fn cli_writes_table_csv_json_and_plots() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("stiff.ron"), stiff_scene().to_ron()).unwrap();
    let args = [
        "tradeoff",
        "stiff.ron",
        "--size",
        "41x29",
        "--repeats",
        "2",
        "--axes",
        "steps,lipschitz",
        "--steps",
        "16,64",
        "--validation",
        "-o",
        "out/study",
    ];
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let o = sdfmarch(dir.path(), cache.path(), &args);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("computed in"), "{t}");
    assert!(
        t.contains("validation:") && t.contains(" 0 warnings or errors"),
        "{t}"
    );
    let rows: Vec<&str> = t
        .lines()
        .filter(|l| l.contains(" f32 ") && l.contains(" spec "))
        .collect();
    assert_eq!(
        rows.len(),
        4,
        "baseline, steps 16, steps 64, Lipschitz off:\n{t}"
    );
    assert!(rows.iter().any(|l| l.starts_with('*')), "{t}");
    assert!(rows.iter().any(|l| l.ends_with("baseline")), "{t}");
    for ext in ["csv", "json", "png", "svg"] {
        let p = dir.path().join(format!("out/study.{ext}"));
        assert!(p.metadata().is_ok_and(|m| m.len() > 100), "{}", p.display());
    }
    let o = sdfmarch(dir.path(), cache.path(), &args);
    let t = text(&o);
    assert!(o.status.success() && t.contains("cached ("), "{t}");
}

/// Bad values fail before any rendering, naming the flag or file, with a non-zero exit.
#[test]
fn cli_rejects_bad_input_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (&["tradeoff", "--relaxation", "1,2.5"], "--relaxation"),
        (&["tradeoff", "--steps", "0"], "--steps"),
        (
            &["tradeoff", "--grid", "steps,speed"],
            "unknown axis 'speed'",
        ),
        (&["tradeoff", "--lipschitz", "maybe"], "expected on or off"),
        (&["tradeoff", "--repeats", "0"], "--repeats"),
        (&["tradeoff", "missing.ron"], "missing.ron"),
    ];
    for (args, needle) in cases {
        let o = sdfmarch(dir.path(), cache.path(), args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} succeeded: {t}");
        assert!(t.contains(needle), "{args:?}: expected '{needle}' in: {t}");
        assert!(!t.contains("panicked"), "{args:?}: {t}");
    }
    assert_eq!(std::fs::read_dir(cache.path()).unwrap().count(), 0);
}

/// `tradeoff` against the oracle (the default): every configuration's error is split into
/// geometry (hit-mask and material flips, depth) and shading (interior colour), and into the
/// pixels next to a silhouette, material edge or checker boundary of the oracle's image and the
/// rest, the parts' squares summing to the whole (relative 1e-9) and the wrong pixels split
/// exactly. On the seed at 64×48 the most accurate configuration's error lies mostly on the
/// boundary pixels: the floor is aliasing (measured in docs/tradeoff.md).
#[test]
fn the_error_against_the_oracle_is_split_into_geometry_shading_and_boundaries() {
    let cache = tempfile::tempdir().unwrap();
    let r = renderer();
    let sweep = Sweep {
        max_steps: vec![64, 1024],
        hit_epsilon: vec![5e-4, 2e-5],
        grid: vec![SweepAxis::Steps, SweepAxis::Epsilon],
        ..Sweep::none()
    };
    let o = Options {
        width: 64,
        height: 48,
        repeats: 1,
        cache_dir: Some(cache.path().to_path_buf()),
        ..Options::default()
    };
    assert_eq!(o.against, Reference::Oracle, "the oracle is the default");
    let study = tradeoff::run(&r, &Scene::seed(), "seed", &sweep, &o, &|_| {}).unwrap();
    assert_eq!(study.reference.kind, Reference::Oracle);
    assert!(
        study.table().contains("the independent oracle"),
        "{}",
        study.table()
    );
    let b = study.reference.boundary_pixels;
    // The seed's checker cells shrink towards the horizon: at 64×48 half the pixels are next
    // to a boundary.
    assert!(b > 64 && b < 64 * 48 * 3 / 4, "{b} boundary pixels");
    for p in &study.points {
        let (e, s) = (&p.errors, &p.errors.split);
        let whole = e.rmse * e.rmse;
        let parts = [
            s.geometry_rmse.powi(2) + s.shading_rmse.powi(2) + s.background_rmse.powi(2),
            s.boundary_rmse.powi(2) + s.rest_rmse.powi(2),
        ];
        for sum in parts {
            assert!(
                (sum - whole).abs() <= 1e-9 * whole.max(1e-30),
                "{}: {sum} vs {whole}",
                p.label
            );
        }
        assert_eq!(s.boundary_wrong + s.rest_wrong, e.wrong, "{}", p.label);
        assert!(
            s.hit_flips >= e.holes,
            "{}: holes are hit-mask flips",
            p.label
        );
    }
    let best = study
        .points
        .iter()
        .find(|p| p.config.max_steps == 1024 && p.config.hit_epsilon == 2e-5)
        .unwrap();
    let s = &best.errors.split;
    eprintln!("{}\nbest: {s:?}", study.table());
    assert!(
        s.boundary_rmse > s.rest_rmse,
        "the floor at 1024 steps, eps 2e-5 lies on the boundaries: {s:?}"
    );
    // The second study reads the oracle's image from the cache.
    let again = tradeoff::run(&r, &Scene::seed(), "seed", &sweep, &o, &|_| {}).unwrap();
    assert!(matches!(again.reference.source, ReferenceSource::Cached(_)));
    // The points are ordered by GPU time, which varies between runs: match them by label.
    for p in &study.points {
        let q = again.points.iter().find(|q| q.label == p.label);
        assert_eq!(q.map(|q| &q.errors), Some(&p.errors), "{}", p.label);
    }
    drop((study, again));
    assert_clean_teardown(r);
}
