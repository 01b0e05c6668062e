//! Error-budgeted rendering (`render --max-error`): the configuration chosen for a budget E
//! renders within E of the oracle at full size, on the seed and on random scenes; a budget no
//! configuration meets is refused with the best error reachable; the study is kept in the
//! tuning cache and reused.
//!
//! Sizes are small (the oracle is f64 per pixel): images of 64×48, studies that judge half of
//! their pixels (every pixel for max-abs), and a sweep of 8 configurations. GPU tests run on the default Vulkan device (lavapipe here) with
//! validation on; without a driver they fail, saying what to install.

use std::path::Path;

use sdfmarch::Precision;
use sdfmarch::gpu::teardown;
use sdfmarch::oracle::generate::Profile;
use sdfmarch::oracle::scenes::random_scene;
use sdfmarch::render::tuning::{TuningCache, TuningEntry, TuningKey};
use sdfmarch::render::{Variant, VulkanRenderer, VulkanSettings};
use sdfmarch::report::tradeoff::{
    self, BudgetOptions, BudgetStudy, BudgetSweep, Metric, StudySource, TradeoffError,
    boundary_mask, errors, render_oracle,
};
use sdfmarch::scene::Scene;

mod common;
use common::renderer;

const FULL: (u32, u32) = (64, 48);
/// Pixels judged by the oracle in a study: half of the image.
const SAMPLES: usize = 1536;

/// A small sweep: the scene's own settings and steps 32, 128, 1024 × epsilon 1e-3, 5e-5, and
/// the scene's own settings on 16×16 tiles — 8 configurations at most.
fn sweep() -> BudgetSweep {
    BudgetSweep {
        max_steps: vec![32, 128, 1024],
        hit_epsilon: vec![1e-3, 5e-5],
        relaxation: vec![1.0],
        workgroups: vec![[8, 8]],
        tiles: vec![[256, 256], [16, 16]],
        one_at_a_time: false,
    }
}

fn options(cache: &Path) -> BudgetOptions {
    BudgetOptions {
        samples: SAMPLES,
        repeats: 1,
        sweep: sweep(),
        tuning_cache: Some(cache.join("tuning.json")),
        ..BudgetOptions::new(FULL.0, FULL.1)
    }
}

/// The random scenes of the test (the oracle's generator), with a step budget that fits their
/// Lipschitz bound as the oracle tests give it.
fn random(seed: u64) -> Scene {
    random_scene(seed, &Profile::default()).0
}

/// The error of a configuration's full-size render against the oracle, in `metric`.
fn full_size_error(
    r: &VulkanRenderer,
    scene: &Scene,
    chosen: &tradeoff::Candidate,
    oracle: &sdfmarch::frame::Frame,
    metric: Metric,
) -> f64 {
    let s = chosen.config.apply(scene);
    let settings = chosen.config.vulkan_settings(&VulkanSettings {
        workgroup: chosen.workgroup,
        tile: chosen.tile,
        ..VulkanSettings::default()
    });
    let frame = r
        .render(&s, FULL.0, FULL.1, &settings, &mut |_, _| {})
        .unwrap()
        .frame;
    let boundary = boundary_mask(scene, oracle);
    metric.of(&errors(oracle, &frame, &boundary, 0.01).unwrap())
}

/// Budgets between the study's best error and its worst, so that the choice is not trivial:
/// the errors of the study's points at a quarter, half and three quarters of the sorted list.
fn budgets(study: &BudgetStudy, metric: Metric) -> Vec<f64> {
    let mut e: Vec<f64> = study.points.iter().map(|p| metric.of(&p.upper)).collect();
    e.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = [1, 2, 3].iter().map(|q| e[q * (e.len() - 1) / 4]).collect();
    out.dedup();
    out
}

/// For each of the seed and two random scenes, for budgets in RMSE and in wrong pixels: the
/// chosen configuration is the fastest of the study within the budget, and every configuration
/// the choice may pick for the budget (its bound within it: which one is fastest depends on the
/// timing, which is noisy on a shared machine) renders within the budget of the oracle's image
/// of every pixel at full size.
#[test]
fn a_configuration_chosen_for_a_budget_renders_within_it_at_full_size() {
    let cache = tempfile::tempdir().unwrap();
    let r = renderer();
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    for (name, scene) in [
        ("seed", Scene::seed()),
        ("random 3", random(3)),
        ("random 8", random(8)),
    ] {
        let o = options(cache.path());
        let (study, _) = tradeoff::study(&r, &scene, &o, &|_, _| {}).unwrap();
        let oracle = render_oracle(&scene, FULL.0, FULL.1, &|_| {}).unwrap();
        for metric in [Metric::Rmse, Metric::Wrong] {
            let measured: Vec<f64> = study
                .points
                .iter()
                .map(|p| full_size_error(&r, &scene, &p.candidate, &oracle, metric))
                .collect();
            for e in budgets(&study, metric) {
                let choice = tradeoff::choose(&study, metric, e).unwrap();
                let eligible: Vec<usize> = (0..study.points.len())
                    .filter(|&i| metric.of(&study.points[i].upper) <= e)
                    .collect();
                let fastest = eligible
                    .iter()
                    .map(|&i| study.points[i].gpu_ms)
                    .fold(f64::INFINITY, f64::min);
                assert_eq!(choice.chosen.gpu_ms, fastest, "{name}: not the fastest");
                for &i in &eligible {
                    let p = &study.points[i];
                    let row = format!(
                        "{name}: {} ≤ {e:.4e}{}: '{}' predicted ≤ {:.4e} (sample {:.4e}), \
                         measured at {}x{} {:.4e}",
                        metric.name(),
                        if p.label == choice.chosen.label {
                            format!(" (chosen, speed-up {:.2})", choice.speedup)
                        } else {
                            String::new()
                        },
                        p.label,
                        metric.of(&p.upper),
                        metric.of(&p.errors),
                        FULL.0,
                        FULL.1,
                        measured[i]
                    );
                    if measured[i] > e {
                        failures.push(row.clone());
                    }
                    rows.push(row);
                }
            }
        }
    }
    eprintln!("{}", rows.join("\n"));
    assert!(
        failures.is_empty(),
        "over budget at full size:\n{}",
        failures.join("\n")
    );
    assert!(teardown(r.into_context()).is_clean());
}

/// A budget below every configuration's error is refused, and the error names the best error
/// the study reached (the smallest of its points) and the configuration that reached it.
#[test]
fn a_too_small_budget_is_refused_with_the_best_error_reachable() {
    let cache = tempfile::tempdir().unwrap();
    let r = renderer();
    let scene = Scene::seed();
    let (study, _) = tradeoff::study(&r, &scene, &options(cache.path()), &|_, _| {}).unwrap();
    let best = study
        .points
        .iter()
        .map(|p| p.upper.rmse)
        .fold(f64::INFINITY, f64::min);
    assert!(best > 0.0, "the seed never matches the oracle exactly");
    match tradeoff::choose(&study, Metric::Rmse, best * 0.5) {
        Err(TradeoffError::Unreachable {
            best: b, metric, ..
        }) => {
            assert_eq!(b, best);
            assert_eq!(metric, "rmse");
        }
        other => panic!("expected a refusal, got {other:?}"),
    }
    let e = tradeoff::choose(&study, Metric::Rmse, best * 0.5).unwrap_err();
    assert!(e.to_string().contains(&format!("{best:.4e}")), "{e}");
    // At exactly the best error the best configuration is chosen.
    assert_eq!(
        tradeoff::choose(&study, Metric::Rmse, best)
            .unwrap()
            .predicted,
        best
    );
    assert!(teardown(r.into_context()).is_clean());
}

/// Max-abs, the largest error of any pixel, is bounded by no sample: a study that judged half
/// of the pixels is refused for it, naming both counts; a study of every pixel gives the exact
/// maximum, and every configuration it finds within a max-abs budget renders within it at full
/// size (and the study's tile variant draws the baseline's picture).
#[test]
fn max_abs_is_chosen_only_from_a_study_of_every_pixel_and_then_holds() {
    let cache = tempfile::tempdir().unwrap();
    let r = renderer();
    let scene = random(3);
    let sampled = options(cache.path());
    let (study, _) = tradeoff::study(&r, &scene, &sampled, &|_, _| {}).unwrap();
    let e = tradeoff::choose(&study, Metric::MaxAbs, 1.0).unwrap_err();
    assert!(
        matches!(e, TradeoffError::SampledMaximum { samples, total: 3072 } if samples == study.samples && samples < 3072),
        "{e:?}"
    );
    let counts = format!("{} of the 3072 pixels", study.samples);
    assert!(e.to_string().contains(&counts), "{e}");
    let every = BudgetOptions {
        samples: (FULL.0 * FULL.1) as usize,
        ..sampled
    };
    let (study, _) = tradeoff::study(&r, &scene, &every, &|_, _| {}).unwrap();
    assert_eq!(study.samples, 3072);
    let oracle = render_oracle(&scene, FULL.0, FULL.1, &|_| {}).unwrap();
    let mut rows = Vec::new();
    for e in budgets(&study, Metric::MaxAbs) {
        tradeoff::choose(&study, Metric::MaxAbs, e).unwrap();
        for p in study
            .points
            .iter()
            .filter(|p| f64::from(p.upper.max_abs) <= e)
        {
            let measured = full_size_error(&r, &scene, &p.candidate, &oracle, Metric::MaxAbs);
            rows.push(format!(
                "max-abs ≤ {e:.4e}: '{}' measured {measured:.4e}",
                p.label
            ));
            assert!(
                measured <= e,
                "over budget at full size:\n{}",
                rows.join("\n")
            );
        }
    }
    let baseline = &study.points[0];
    let tiled = study
        .points
        .iter()
        .find(|p| p.candidate.tile == [16, 16])
        .expect("the sweep's tile variant");
    assert_eq!(tiled.label, "tile 16x16");
    assert_eq!(tiled.errors, baseline.errors, "a tile changes no pixel");
    eprintln!("{}", rows.join("\n"));
    assert!(teardown(r.into_context()).is_clean());
}

/// The study is kept in the tuning cache, keyed like the dispatch entries (device, driver,
/// scene, size class, precision, variant) and the sample count: the second request is
/// answered from it; another sample count or scene is measured again; the dispatch entries of
/// the file are kept.
#[test]
fn the_study_is_kept_in_the_tuning_cache_and_reused() {
    let cache = tempfile::tempdir().unwrap();
    let r = renderer();
    let scene = Scene::seed();
    let o = BudgetOptions {
        samples: 64,
        ..options(cache.path())
    };
    let path = o.tuning_cache.clone().unwrap();
    let mut dispatch = TuningCache::default();
    let key = TuningKey::new(
        r.context().info(),
        &scene,
        64,
        48,
        Precision::F32,
        Variant::Specialised,
    );
    dispatch.insert(TuningEntry::new(key, "test", [16, 8], [64, 48], [64, 48]));
    dispatch.save(&path).unwrap();
    let (first, s1) = tradeoff::study(&r, &scene, &o, &|_, _| {}).unwrap();
    assert_eq!(s1, StudySource::Measured);
    let (second, s2) = tradeoff::study(&r, &scene, &o, &|_, _| {}).unwrap();
    assert_eq!(s2, StudySource::Cached);
    assert_eq!(first, second);
    let file = TuningCache::load(&path).unwrap();
    assert_eq!(file.studies.len(), 1);
    assert_eq!(file.studies[0].key.precision, Precision::F32);
    assert_eq!(file.studies[0].samples, 64);
    assert_eq!(file.entries.len(), 1, "the dispatch entry is kept");
    // Another sample count is another study; the first stays.
    let other = BudgetOptions {
        samples: 48,
        ..o.clone()
    };
    let (_, s3) = tradeoff::study(&r, &scene, &other, &|_, _| {}).unwrap();
    assert_eq!(s3, StudySource::Measured);
    assert_eq!(TuningCache::load(&path).unwrap().studies.len(), 2);
    // Another scene: measured again.
    let mut moved = scene.clone();
    moved.camera.eye.x += 0.5;
    let (_, s4) = tradeoff::study(&r, &moved, &o, &|_, _| {}).unwrap();
    assert_eq!(s4, StudySource::Measured);
    let (_, s5) = tradeoff::study(&r, &scene, &o, &|_, _| {}).unwrap();
    assert_eq!(s5, StudySource::Cached);
    assert!(teardown(r.into_context()).is_clean());
}

/// `sdfmarch render --max-error` as a user runs it (the default sweep, 51 configurations on the
/// seed): the first run measures the study and says what it chose, its predicted error and
/// speed-up and writes the image; the second reads the study from the tuning cache; a budget
/// no configuration meets is refused with the best error reachable and a non-zero exit, and
/// writes no image; bad values are refused by flag.
#[test]
fn render_with_a_budget_says_what_it_chose_and_refuses_what_it_cannot_meet() {
    let dir = tempfile::tempdir().unwrap();
    let cache = tempfile::tempdir().unwrap();
    let run = |args: &[&str]| {
        common::run_sdfmarch(
            dir.path(),
            args,
            &[("SDFMARCH_CACHE_DIR", cache.path().as_os_str())],
        )
    };
    let base = [
        "render",
        "--size",
        "64x48",
        "--samples",
        "1536",
        "--validation",
    ];
    let with =
        |extra: &[&'static str]| -> Vec<&str> { base.iter().chain(extra).copied().collect() };
    let o = run(&with(&["--max-error", "0.2", "-o", "a.png"]));
    let t = common::output_text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("budget study: 51 configurations at 64x48"),
        "{t}"
    );
    assert!(
        t.contains("max-error 2e-1 (rmse): chose") && t.contains("predicted rmse ≤"),
        "{t}"
    );
    assert!(t.contains("x the speed of the scene's own settings"), "{t}");
    assert!(t.contains(" 0 warnings or errors"), "{t}");
    assert!(dir.path().join("a.png").is_file());
    let o = run(&with(&[
        "--max-error",
        "12",
        "--metric",
        "wrong",
        "-o",
        "b.png",
    ]));
    let t = common::output_text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("from the tuning cache") && !t.contains("against the oracle at"),
        "{t}"
    );
    let o = run(&with(&["--max-error", "1e-6", "-o", "c.png"]));
    let t = common::output_text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("no configuration meets --max-error 1e-6 (rmse): the best error"),
        "{t}"
    );
    assert!(!dir.path().join("c.png").exists());
    for (args, flag) in [
        (&["--max-error=-1"][..], "--max-error"),
        (&["--max-error", "0.1", "--samples", "0"][..], "--samples"),
        (
            &["--max-error", "0.1", "--backend", "cpu"][..],
            "--max-error",
        ),
        (&["--metric", "wrong"][..], "--max-error"),
        (
            &["--max-error", "0.5", "--metric", "max-abs"][..],
            "--samples 1536 with --metric max-abs",
        ),
    ] {
        let o = run(&with(args));
        let t = common::output_text(&o);
        assert!(!o.status.success() && t.contains(flag), "{args:?}: {t}");
    }
}
