//! The stability suite (`scenes/stiff/`, `scenes/extreme/`): every property of the numerical
//! stability issue, case by case, on lavapipe (validation on, clean teardown) and the CPU:
//!
//! - no NaN or Inf pixel in any render of any case (GPU and CPU, f32 and f64, Lipschitz on and
//!   off);
//! - with Lipschitz handling on, no holes and no overshoots in the stiff cases — and with it off,
//!   the stiff warps do overshoot (and the strongest twist leaves holes), so the detector works;
//! - the distance-relative epsilon keeps the far cases converging (no ray out of steps), although
//!   `far_1e5` asks for an epsilon below what f32 resolves;
//! - degenerate gradients fall back to the reversed ray direction, in every precision;
//! - f64 removes the far-distance error that f32 shows: the f32 error grows with the distance,
//!   the f64 GPU render is the f64 CPU render, and f64 sees the object from 1e5 as from 1e3;
//! - the GPU agrees with the CPU (bounds of tests/gpu_vs_cpu.rs) in both precisions, its
//!   diagnostic kernel counts what the CPU counts and renders the same image;
//! - a tall twisted column (angles ~3000 rad) renders on a device whose sin/cos are only good on
//!   [−π, π] thanks to the range reduction, and not without it;
//! - `sdfmarch info` warns about high Lipschitz bounds and extreme scales with a step estimate.
//!
//! Without a Vulkan driver the GPU tests fail, saying what to install; they never skip.

use std::collections::BTreeSet;
use std::path::Path;

use sdfmarch::Precision;
use sdfmarch::codegen::{self, Variant};
use sdfmarch::cpu::Shader;
use sdfmarch::frame::diff::diff;
use sdfmarch::gpu::teardown;
use sdfmarch::plan::march::Algorithm;
use sdfmarch::render::diagnostics::TrigOptions;
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::report::stability::{
    self, AgreementBounds, Case, CaseReport, Options, label, run_case,
};
use sdfmarch::scene::Scene;
use sdfmarch::scene::builder::*;
use sdfmarch::scene::numerics::{self, WarningKind};
use sdfmarch::vec3::V3;

mod common;
use common::renderer;

fn assert_clean_teardown(r: VulkanRenderer) {
    let msgs = r.context().validation_messages();
    let problems: Vec<_> = msgs
        .iter()
        .filter(|m| m.severity >= sdfmarch::gpu::Severity::Warning)
        .collect();
    assert!(problems.is_empty(), "validation: {problems:#?}");
    let report = teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

fn suite() -> Vec<Case> {
    stability::builtin_suite().expect("the built-in suite parses")
}

fn case(name: &str) -> Case {
    suite()
        .into_iter()
        .find(|c| c.name == name)
        .unwrap_or_else(|| panic!("no case {name}"))
}

fn run<'a>(c: &'a CaseReport, label: &str) -> &'a stability::RunStats {
    c.run(label)
        .unwrap_or_else(|| panic!("{}: no run {label}", c.id()))
}

/// What every case must show, whatever its group: no NaN/Inf anywhere, GPU and CPU agree in
/// both precisions (and with Lipschitz off), the GPU diagnostics count what the CPU counts.
fn assert_common(c: &CaseReport) {
    for r in &c.runs {
        assert_eq!(r.non_finite, 0, "{} {}: NaN/Inf pixels", c.id(), r.label);
    }
    assert!(
        c.agreement_of(Precision::F32, true).is_some()
            && c.agreement_of(Precision::F64, true).is_some(),
        "{}: GPU runs missing",
        c.id()
    );
    for a in &c.agreement {
        assert!(
            a.within_bounds,
            "{}: GPU and CPU disagree in {} (Lipschitz {}): {a:?}",
            c.id(),
            a.precision,
            a.lipschitz
        );
        // Same formulas, same order: the diagnostic counters agree up to a flipped ray or two.
        assert!(
            a.overshoot_rays_diff.abs() <= 2,
            "{}: GPU and CPU count different overshoots: {a:?}",
            c.id()
        );
        if a.precision == Precision::F64 {
            assert_eq!(a.identical, a.pixels, "{}: f64 not bit-identical", c.id());
        }
    }
    for (gpu, cpu) in [
        (label::GPU_F32, label::CPU_F32),
        (label::GPU_F64, label::REFERENCE),
    ] {
        let (g, k) = (run(c, gpu), run(c, cpu));
        assert_eq!(
            g.normal_fallbacks,
            k.normal_fallbacks,
            "{}: {gpu} and {cpu} fall back at different pixels",
            c.id()
        );
        assert_eq!(g.out_of_steps, k.out_of_steps, "{}: {gpu} vs {cpu}", c.id());
    }
}

#[test]
fn the_suite_lists_every_scene_file_of_the_stiff_and_extreme_folders() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut on_disk = BTreeSet::new();
    for group in ["stiff", "extreme"] {
        for e in std::fs::read_dir(root.join(group)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "ron") {
                let name = p.file_stem().unwrap().to_string_lossy().to_string();
                on_disk.insert(format!("{group}/{name}"));
                // The file on disk is the text embedded in the binary.
                let text = std::fs::read_to_string(&p).unwrap();
                assert!(
                    stability::SUITE
                        .iter()
                        .any(|(g, n, t)| *g == group && *n == name && *t == text),
                    "{group}/{name}.ron is not in report::stability::SUITE (or differs)"
                );
            }
        }
    }
    let listed: BTreeSet<String> = stability::SUITE
        .iter()
        .map(|(g, n, _)| format!("{g}/{n}"))
        .collect();
    assert_eq!(listed, on_disk);
    assert_eq!(suite().len(), on_disk.len());
    // The same cases read from the folder.
    let from_dir = stability::suite_in(&root.join("stiff")).unwrap();
    assert!(from_dir.iter().all(|c| c.group == "stiff"));
    assert_eq!(
        from_dir.len(),
        on_disk.iter().filter(|n| n.starts_with("stiff/")).count()
    );
}

/// Per stiff case: does Lipschitz handling off overshoot, and leave holes? (Measured: the bend
/// and the column of the `bend` case land outside when they overstep at this view.)
const STIFF: &[(&str, bool, bool)] = &[
    ("bend", false, false),
    ("edges_corners", false, false),
    ("noise", true, false),
    ("onion_thin", false, false),
    ("smooth_k_large", false, false),
    ("smooth_k_small", false, false),
    ("twist_l2", true, false),
    ("twist_l20", true, true),
    ("twist_l5", true, false),
];

#[test]
fn stiff_cases_have_no_nan_no_holes_and_no_overshoots_with_lipschitz_handling_on() {
    let r = renderer();
    let cases: Vec<Case> = suite().into_iter().filter(|c| c.group == "stiff").collect();
    assert_eq!(
        cases.len(),
        STIFF.len(),
        "a stiff case without expectations"
    );
    let mut mean_steps = Vec::new();
    for c in &cases {
        let &(_, overshoots_off, holes_off) = STIFF
            .iter()
            .find(|(n, ..)| *n == c.name)
            .unwrap_or_else(|| panic!("no expectation for {}", c.name));
        let rep = run_case(c, &Options::default(), Some(&r)).unwrap();
        eprint!("{}", report_of(&rep).table());
        assert_common(&rep);
        for x in rep.runs.iter().filter(|x| x.lipschitz) {
            assert_eq!(x.holes, 0, "{} {}: holes", rep.id(), x.label);
            assert_eq!(x.overshoot_rays, 0, "{} {}: overshoots", rep.id(), x.label);
            assert_eq!(x.out_of_steps, 0, "{} {}: out of steps", rep.id(), x.label);
            assert!(x.hits > 0, "{} {}: nothing hit", rep.id(), x.label);
        }
        if rep.lipschitz > 1.0 {
            for l in [label::CPU_F32_LOFF, label::GPU_F32_LOFF] {
                let off = run(&rep, l);
                assert_eq!(
                    off.overshoot_rays > 0,
                    overshoots_off,
                    "{} {l}: {off:?}",
                    rep.id()
                );
                assert_eq!(off.holes > 0, holes_off, "{} {l}: {off:?}", rep.id());
                // Handling off is cheaper: that is what the bound costs.
                assert!(off.mean_steps < run(&rep, label::REFERENCE).mean_steps);
            }
        } else {
            assert!(rep.run(label::CPU_F32_LOFF).is_none());
        }
        if c.name.starts_with("twist_l") {
            mean_steps.push((rep.lipschitz, run(&rep, label::REFERENCE).mean_steps));
        }
    }
    // Steps scale with the Lipschitz bound: L = 2, 5, 20. The mean is over every pixel, and a
    // ray that never enters the column's cylinder takes no step at any L, so the mean grows less
    // than L does (measured: 1.9x from L = 2 to 5, 2.2x from 5 to 20); unscaled steps would
    // not grow at all.
    mean_steps.sort_by(|a, b| a.0.total_cmp(&b.0));
    eprintln!("twists: (L, mean steps) {mean_steps:?}");
    assert!(
        mean_steps.windows(2).all(|w| w[1].1 > 1.5 * w[0].1),
        "steps do not grow with L: {mean_steps:?}"
    );
    assert_clean_teardown(r);
}

fn report_of(c: &CaseReport) -> stability::StabilityReport {
    stability::StabilityReport {
        device: None,
        width: 97,
        height: 61,
        cases: vec![c.clone()],
        trig: None,
    }
}

#[test]
fn extreme_cases_have_no_nan_converge_far_away_and_f64_removes_the_far_error_of_f32() {
    let r = renderer();
    let mut far_err = Vec::new();
    for c in suite().into_iter().filter(|c| c.group == "extreme") {
        let rep = run_case(&c, &Options::default(), Some(&r)).unwrap();
        eprint!("{}", report_of(&rep).table());
        assert_common(&rep);
        match c.name.as_str() {
            n if n.starts_with("far_") => {
                for x in &rep.runs {
                    assert_eq!(x.out_of_steps, 0, "{n} {}: out of steps", x.label);
                    assert_eq!(x.holes, 0, "{n} {}: holes", x.label);
                    assert!(x.hits > 1000, "{n} {}: {} hits", x.label, x.hits);
                }
                let f32_run = run(&rep, label::CPU_F32);
                let f32_err = (f32_run.max_abs_vs_ref, f32_run.ghosts + f32_run.edge_misses);
                far_err.push((n.to_string(), f32_err));
                assert_eq!(run(&rep, label::GPU_F64).rmse_vs_ref, 0.0, "{n}");
            }
            "huge_1e5_surface" => {
                // The guard keeps the planet's f32 march converging and its normals defined
                // (unguarded: 390 fallbacks); f64 needs no guard.
                let e = &rep.epsilons_f32;
                assert!(e.guarded && !rep.epsilons_f64.guarded);
                for x in &rep.runs {
                    assert_eq!(x.out_of_steps, 0, "{} out of steps", x.label);
                    assert_eq!(x.holes, 0, "{} holes", x.label);
                    assert!(x.normal_fallbacks <= 2, "{}: {x:?}", x.label);
                }
            }
            "inside_solid" => {
                // Every ray starts inside and stops at the eye, the sphere's centre, where the
                // gradient vanishes: every backend and precision falls back, at every pixel.
                for x in &rep.runs {
                    assert_eq!(x.hits, 5917, "{}", x.label);
                    assert_eq!(x.normal_fallbacks, 5917, "{}", x.label);
                    assert_eq!(x.overshoot_rays, 0, "{}", x.label);
                }
            }
            "grazing_plane" => {
                // Rays just below the horizon need more than 256 steps; they are the same rays on
                // every backend, none of them a NaN, and no pixel is a hole.
                for x in &rep.runs {
                    assert!(x.out_of_steps < 300, "{}: {x:?}", x.label);
                    assert_eq!(x.holes + x.edge_misses + x.ghosts, 0, "{}", x.label);
                }
                // Marched (`--kernel naive`: the scene-aware plan intersects the lone plane
                // exactly, in one step, and no ray runs out), they are the horizon row (rays
                // parallel to the plane, whose distance never shrinks: 20000 steps of 0.05 to the
                // far plane) and its neighbours: above it the distance grows too slowly to reach
                // the far plane (1000) in 256 steps, below it rays meet the plane at 0.9° and need
                // about ln(θ/ε_rel)/θ ≈ 220 steps or more.
                let render =
                    |a| sdfmarch::cpu::render_with(&c.scene, 97, 61, Precision::F64, a, &|_| {});
                let exact = render(Algorithm::SceneAware);
                assert!(
                    (0..exact.len())
                        .all(|i| exact.outcome[i] != sdfmarch::frame::Outcome::MaxSteps)
                );
                let f = render(Algorithm::Naive);
                let rows: BTreeSet<u32> = (0..f.len())
                    .filter(|&i| f.outcome[i] == sdfmarch::frame::Outcome::MaxSteps)
                    .map(|i| i as u32 / f.width)
                    .collect();
                eprintln!("grazing: rows out of steps {rows:?}");
                assert!(rows.contains(&30) && rows.iter().all(|r| (29..=31).contains(r)));
                assert!(
                    (0..97).all(|x| f.outcome[f.index(x, 30)] != sdfmarch::frame::Outcome::Hit)
                );
            }
            _ => {
                for x in &rep.runs {
                    assert_eq!(x.out_of_steps, 0, "{} {}", rep.id(), x.label);
                    assert_eq!(x.holes, 0, "{} {}", rep.id(), x.label);
                }
            }
        }
        if c.name == "far_1e5" {
            // hit_epsilon 2.1e-8 is below half an f32 ulp of the distance (6e-8): unguarded, the
            // f32 march stalls (measured: 327 rays out of steps, 216 holes); guarded it converges.
            assert!(c.scene.settings.hit_epsilon < 0.5 * f64::from(f32::EPSILON));
            assert!(rep.epsilons_f32.guarded);
            assert!(
                rep.warnings
                    .iter()
                    .any(|w| w.kind == WarningKind::CoarseF32)
            );
            assert!(
                rep.warnings
                    .iter()
                    .any(|w| w.kind == WarningKind::FarCamera)
            );
        }
    }
    eprintln!("far cases, f32 against f64 (max interior |Δ|, silhouette flips): {far_err:?}");
    assert_eq!(far_err.len(), 3);
    // The f32 error grows with the distance, by an order of magnitude from 1e3 to 1e5, in the
    // colour of the surface and in its silhouette.
    let (e3, e4, e5) = (far_err[0].1, far_err[1].1, far_err[2].1);
    assert!(
        e3.0 < e4.0 && e4.0 < e5.0 && e5.0 > 10.0 * e3.0,
        "{far_err:?}"
    );
    assert!(e5.1 > 10 * e3.1.max(1), "{far_err:?}");
    assert_clean_teardown(r);
}

#[test]
fn f64_sees_the_object_from_1e5_as_from_1e3_and_f32_does_not() {
    // far_1e3 and far_1e5 frame the same object the same way (the field of view scales as 1/D,
    // the epsilon with the distance), so their ideal images differ only by the perspective, ~1e-3.
    let near = case("far_1e3").scene;
    let far = case("far_1e5").scene;
    let render = |s: &Scene, p| sdfmarch::cpu::render(s, 97, 61, p, &|_| {});
    let d64 = diff(
        &render(&near, Precision::F64),
        &render(&far, Precision::F64),
        0.0,
    )
    .unwrap();
    let d32 = diff(
        &render(&near, Precision::F32),
        &render(&far, Precision::F32),
        0.0,
    )
    .unwrap();
    eprintln!(
        "1e3 vs 1e5, f64: {}\n1e3 vs 1e5, f32: {}",
        d64.summary(),
        d32.summary()
    );
    assert!(
        d64.rmse < 0.2 * d32.rmse,
        "f64 {} vs f32 {}",
        d64.rmse,
        d32.rmse
    );
    assert!(d64.flips <= 6, "f64: {}", d64.summary());
    assert!(d32.flips > 5 * d64.flips.max(4), "f32: {}", d32.summary());
}

#[test]
fn a_degenerate_gradient_falls_back_to_the_reversed_ray_in_both_precisions() {
    // At the centre of a sphere every central difference cancels; in f32 rounding noise is left
    // (p ± e is not exact around 1), which must not pass for a gradient.
    let scene = Scene::new(sphere(2.0).translate([0.0, 1.0, 0.0]));
    let a = scene.analyse();
    let fallback32 = V3::new(0.0f32, 0.0, -1.0);
    let s32 = Shader::<f32>::new(&scene, &a, 8, 8);
    let (n, fell) = s32.normal_checked(V3::new(0.0, 1.0, 0.0), 1e-3, fallback32);
    assert!(fell && n == fallback32, "f32: {n:?}");
    let s64 = Shader::<f64>::new(&scene, &a, 8, 8);
    let fallback64 = V3::new(0.6, 0.0, -0.8);
    let (n, fell) = s64.normal_checked(V3::new(0.0, 1.0, 0.0), 1e-3, fallback64);
    assert!(fell && n == fallback64, "f64: {n:?}");
    // Next to the centre the gradient is real and no fallback is used.
    let (n, fell) = s32.normal_checked(V3::new(0.5, 1.0, 0.0), 1e-3, fallback32);
    assert!(!fell && (n.x - 1.0).abs() < 1e-5, "{n:?}");
    // A NaN or infinite gradient falls back too.
    let nan = Scene::new(sphere(1.0).translate([0.0, 0.0, 0.0]));
    let s = Shader::<f32>::new(&nan, &nan.analyse(), 8, 8);
    let (n, fell) = s.normal_checked(V3::new(f32::NAN, 0.0, 0.0), 1e-3, fallback32);
    assert!(fell && n == fallback32);
    let (n, fell) = s.normal_checked(V3::new(f32::INFINITY, 0.0, 0.0), 1e-3, fallback32);
    assert!(fell && n == fallback32);
}

#[test]
fn the_diagnostic_kernel_renders_the_image_of_the_plain_kernel_and_counts_like_the_cpu() {
    let r = renderer();
    let mut stiff = case("twist_l5").scene;
    stiff.settings.lipschitz = false;
    for (name, scene) in [("seed", Scene::seed()), ("twist_l5 L-off", stiff)] {
        let plain = r
            .render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {})
            .unwrap()
            .frame;
        let (diag_frame, diag) = stability::render_gpu_with_diagnostics(
            &r,
            &scene,
            97,
            61,
            Precision::F32,
            [8, 8],
            TrigOptions::default(),
        )
        .unwrap();
        assert!(
            plain == diag_frame,
            "{name}: {}",
            diff(&plain, &diag_frame, 0.0).unwrap().summary()
        );
        let (_, cpu) =
            sdfmarch::render::diagnostics::cpu_diagnostics(&scene, 97, 61, Precision::F32);
        assert_eq!(diag.overshoots, cpu.overshoots, "{name}");
        assert_eq!(diag.normal_fallback, cpu.normal_fallback, "{name}");
        if name != "seed" {
            assert!(
                diag.overshooting_pixels() > 100,
                "{name}: {}",
                diag.overshooting_pixels()
            );
        }
    }
    let k = codegen::generate(
        &Scene::seed(),
        &Scene::seed().analyse(),
        Precision::F32,
        Variant::Specialised,
    );
    assert!(!k.has_diagnostics() && k.clone().with_diagnostics().has_diagnostics());
    assert_clean_teardown(r);
}

#[test]
fn the_tall_column_renders_on_a_spec_minimum_device_only_with_range_reduction() {
    let r = renderer();
    let c = case(stability::TRIG_CASE);
    let study = stability::trig_study(&c, &Options::default(), &r).unwrap();
    eprint!("{}", study.table());
    assert!(
        study.max_angle > 900.0 * std::f64::consts::PI,
        "{}",
        study.max_angle
    );
    let row = |trig: &str, reduced: bool| {
        study
            .rows
            .iter()
            .find(|x| x.trig == trig && x.reduced == reduced)
            .unwrap()
            .clone()
    };
    // lavapipe's own sin/cos are accurate far beyond pi: both agree with the CPU.
    assert!(row("driver", true).within_bounds && row("driver", false).within_bounds);
    // A device only as good as the specification requires: with reduced angles the column is
    // where the CPU has it (no flip); with raw angles of ~3000 rad it is lost.
    let good = row("spec-minimum", true);
    assert!(good.within_bounds && good.flips == 0, "{good:?}");
    let cpu = sdfmarch::cpu::render(&c.scene, 97, 61, Precision::F32, &|_| {});
    let hits = cpu.outcome_counts()[0];
    let bad = row("spec-minimum", false);
    assert!(
        !bad.within_bounds && bad.flips * 2 > hits,
        "{bad:?} of {hits} hits"
    );
    // The shipped kernels reduce: the angles sin/cos see stay within [-pi, pi]. The column's
    // angles reach ~3000 rad where the kernel evaluates it, so its twist keeps the reduction
    // (a twist the plan bounds within ±3 skips it: plan::trig).
    let reducing = |k: &codegen::Kernel| {
        let src = k.expanded_source();
        src.contains("= twist_point(") && !src.contains("= twist_point_near(")
    };
    let k = codegen::generate(
        &c.scene,
        &c.scene.analyse(),
        Precision::F32,
        Variant::Specialised,
    );
    assert!(k.includes().contains(&"trig_reduce.glsl"));
    assert!(
        k.expanded_source()
            .contains("rsincos(reduce ? reduce_angle(angle) : angle")
    );
    assert!(reducing(&k));
    assert_clean_teardown(r);
}

#[test]
fn info_warnings_name_the_cost_of_stiff_and_extreme_scenes_in_steps() {
    let warnings = |s: &Scene| numerics::warnings(s, &s.analyse());
    assert!(
        warnings(&Scene::seed()).is_empty(),
        "{:?}",
        warnings(&Scene::seed())
    );
    // High Lipschitz bounds: a warning with a step estimate that grows with L.
    let mut est = Vec::new();
    for n in ["twist_l2", "twist_l5", "twist_l20"] {
        let w = warnings(&case(n).scene);
        let high = w
            .iter()
            .find(|w| w.kind == WarningKind::HighLipschitz)
            .unwrap_or_else(|| panic!("{n}: {w:?}"));
        assert!(high.message.contains("steps"), "{}", high.message);
        est.push(high.steps.unwrap());
    }
    assert!(est.windows(2).all(|w| w[1] > 2.0 * w[0]), "{est:?}");
    // A step budget below the estimate.
    let mut short = case("twist_l20").scene;
    short.settings.max_steps = 100;
    assert!(
        warnings(&short)
            .iter()
            .any(|w| w.kind == WarningKind::StepBudget)
    );
    // Lipschitz handling off.
    let mut off = case("twist_l5").scene;
    off.settings.lipschitz = false;
    assert!(
        warnings(&off)
            .iter()
            .any(|w| w.kind == WarningKind::LipschitzOff)
    );
    // Tiny objects with the default absolute epsilons; the shipped tiny case scales them.
    let naive = Scene::new(sphere(1e-4)).with_camera([0.0, 0.0, -5e-4], [0.0; 3], 45.0);
    assert!(
        warnings(&naive)
            .iter()
            .any(|w| w.kind == WarningKind::TinyFeatures)
    );
    assert!(
        !warnings(&case("tiny_1e-4").scene)
            .iter()
            .any(|w| w.kind == WarningKind::TinyFeatures)
    );
    // Coordinates f32 cannot resolve, a far camera, a far plane short of the scene.
    let huge = warnings(&case("huge_1e5_surface").scene);
    assert!(huge.iter().any(|w| w.kind == WarningKind::CoarseF32));
    let mut short_far = case("far_1e3").scene;
    short_far.settings.far = 100.0;
    assert!(
        warnings(&short_far)
            .iter()
            .any(|w| w.kind == WarningKind::FarPlane)
    );
    // The estimate of steps to close a gap: L·ln(gap/eps) for large L, 1 at L = 1.
    assert_eq!(numerics::steps_to_close(3.0, 1e-3, 1.0), 1.0);
    let s20 = numerics::steps_to_close(3.0, 1e-3, 20.0);
    assert!((s20 - 20.0 * (3e3f64).ln()).abs() < 0.05 * s20, "{s20}");
    // At L = 10²⁹ (a displacement of frequency 10³⁰) 1 − 1/L is 1 in f64: the estimate came out
    // as −∞ ("about -inf steps") and no step-budget warning followed.
    let huge = numerics::steps_to_close(3.0, 1e-3, 1e29);
    assert!(
        huge.is_finite() && (huge / (1e29 * (3e3f64).ln()) - 1.0).abs() < 1e-6,
        "{huge}"
    );
}

#[test]
fn the_stability_and_info_commands_print_tables_json_and_warnings() {
    let exe = env!("CARGO_BIN_EXE_sdfmarch");
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("stability.json");
    let out = std::process::Command::new(exe)
        .args([
            "stability",
            "--device",
            "llvmpipe",
            "--case",
            "twist_l2",
            "--check",
            "--json",
        ])
        .arg(&json)
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");
    for col in [
        "NaN/Inf",
        "holes",
        "out",
        "over",
        "fallback",
        label::GPU_F64,
        "GPU vs CPU",
    ] {
        assert!(stdout.contains(col), "{col} missing:\n{stdout}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["cases"].as_array().unwrap().len(), 1);
    assert_eq!(v["cases"][0]["name"], "twist_l2");
    assert_eq!(v["cases"][0]["runs"][0]["label"], label::REFERENCE);
    assert!(v["cases"][0]["runs"][0]["holes"].is_u64());
    // A case filter that matches nothing is an error naming the flag.
    let bad = std::process::Command::new(exe)
        .args(["stability", "--cpu-only", "--case", "no_such_case"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--case no_such_case"));
    // info warns about the stiff twist and says what it costs in steps.
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/stiff/twist_l20.ron");
    let info = std::process::Command::new(exe)
        .arg("info")
        .arg(&scene)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&info.stdout);
    assert!(info.status.success());
    assert!(text.contains("warning: Lipschitz bound 20.00"), "{text}");
    assert!(text.contains("steps"), "{text}");
    let seed = std::process::Command::new(exe)
        .arg("info")
        .output()
        .unwrap();
    assert!(!String::from_utf8_lossy(&seed.stdout).contains("warning"));
}

#[test]
fn the_suite_is_valid_and_the_check_lists_failures() {
    // A report with a NaN pixel and a hole in a stiff case fails the check, naming both.
    let c = case("twist_l2");
    let mut rep = run_case(
        &c,
        &Options {
            width: 24,
            height: 16,
            ..Options::default()
        },
        None,
    )
    .unwrap();
    let mut report = report_of(&rep);
    assert!(report.failures().is_empty(), "{:?}", report.failures());
    rep.runs[1].non_finite = 3;
    rep.runs[1].holes = 2;
    report.cases = vec![rep];
    let f = report.failures();
    assert_eq!(f.len(), 2, "{f:?}");
    assert!(f[0].contains("NaN/Inf") && f[1].contains("holes"), "{f:?}");
    // Agreement bounds are those of tests/gpu_vs_cpu.rs.
    assert_eq!(AgreementBounds::of(Precision::F32).interior, 2e-4);
    assert_eq!(AgreementBounds::of(Precision::F64).interior, 1e-6);
}

#[test]
fn ordinary_scenes_keep_their_epsilons_in_both_precisions() {
    // The precision guard only changes scenes f32 cannot resolve: none of the example, catalogue
    // or random scenes.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut scenes: Vec<(String, Scene)> = Vec::new();
    for e in std::fs::read_dir(&root).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "ron") {
            scenes.push((p.display().to_string(), Scene::from_ron_file(&p).unwrap()));
        }
    }
    for (n, s) in sdfmarch::testing::catalog::single_feature_scenes() {
        scenes.push((n.to_string(), s));
    }
    for seed in 0..48 {
        scenes.push((
            format!("random-{seed}"),
            sdfmarch::testing::random::random_scene(seed, 4),
        ));
    }
    for (name, s) in &scenes {
        let a = s.analyse();
        for p in [Precision::F32, Precision::F64] {
            let e = numerics::effective_epsilons(s, &a, p);
            assert!(!e.guarded, "{name} {p}: {e:?}");
        }
    }
}

/// `stability --check` fails on ghosts. The fixture stands for a defect of the shared plan
/// (fault injection, `run_case_with_truth`): a rounded cube (marched: the scene-aware plan
/// intersects a lone sphere exactly, whatever its epsilon, so a sphere would show no ghost)
/// rendered with the hit epsilon the f32 guard once gave a unit sphere under a scale-down (0.024
/// absolute, defect 2 of docs/correctness.md: drawn 2.4 % too large), judged by the oracle
/// against the scene as written. The CPU f64 reference marches the same inflated epsilon, so
/// against it there is no ghost; the oracle sees the ring of pixels outside the cube, and the
/// check names them. The scene as written has
/// none.
#[test]
fn the_check_fails_on_ghost_pixels_against_the_oracle() {
    let truth =
        Scene::new(rounded_box([0.7, 0.7, 0.7], 0.3)).with_camera([0.9, 0.7, -3.0], [0.0; 3], 45.0);
    let mut defect = truth.clone();
    defect.settings.hit_epsilon_floor = 0.024;
    let case = |scene: &Scene| Case {
        group: "fixture".into(),
        name: "inflated_epsilon".into(),
        scene: scene.clone(),
    };
    let options = Options {
        width: 48,
        height: 36,
        ..Options::default()
    };
    let rep = stability::run_case_with_truth(&case(&defect), &options, None, &truth).unwrap();
    for r in &rep.runs {
        let k = r.oracle.expect("judged by the oracle");
        assert_eq!(
            r.ghosts, 0,
            "{}: the converged reference sees no ghost",
            r.label
        );
        assert!(k.ghosts >= 8, "{}: {k:?}", r.label);
        assert_eq!(k.holes + k.overshoots, 0, "{}: {k:?}", r.label);
        eprintln!("{}: {k:?}", r.label);
    }
    let f = report_of(&rep).failures();
    assert!(
        f.len() == rep.runs.len() && f.iter().all(|l| l.contains("ghost pixels")),
        "{f:?}"
    );
    let clean = run_case(&case(&truth), &options, None).unwrap();
    assert!(
        report_of(&clean).failures().is_empty(),
        "{:?}",
        report_of(&clean).failures()
    );
    assert!(
        clean
            .runs
            .iter()
            .all(|r| r.oracle.is_some_and(|k| k.ghosts == 0))
    );
}
