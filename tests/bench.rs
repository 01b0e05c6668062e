//! The benchmark's correctness (no timings are asserted): every runner's picture is right by the
//! oracle (near misses allowed), a runner the oracle calls wrong fails its case, the hand-written
//! baselines draw the same scenes, the report holds what it claims, bad specs are refused
//! (the kernel caches and the compile measurement: `tests/bench_compile.rs`).

use sdfmarch::gpu::GpuOptions;
use sdfmarch::render::{KernelSource, VulkanRenderer, VulkanSettings};
use sdfmarch::report::bench::{self, Agreement, BenchSpec, OracleJudgement, Runner, Verdict};
use sdfmarch::scene::Scene;

fn options() -> GpuOptions {
    GpuOptions {
        validation: true,
        ..GpuOptions::default()
    }
}

/// One case of the small bench: every runner's picture right by the oracle at the judged size,
/// the report's numbers consistent, the images against the specialised kernel's as expected.
fn check_case(c: &bench::Case) {
    let judged = if c.name == "seed" {
        (48, 32)
    } else if c.primitives <= 16 {
        (64, 48)
    } else {
        (32, 24)
    };
    for m in &c.runs {
        // Every runner's picture is right by the oracle, the hand-written ones included:
        // no wrong pixel, at most near misses at grazed silhouettes.
        let j = m.oracle.as_ref().expect("every runner is judged");
        assert!(
            (j.width, j.height) == judged && j.wrong == 0 && j.verdict != Verdict::Wrong,
            "{} {:?}: {j:?}",
            c.name,
            m.runner
        );
        assert_eq!(j.agree + j.near + j.other_excused, j.pixels, "{j:?}");
        let on_cpu = matches!(m.runner, Runner::Cpu | Runner::CpuPort);
        let shape = if on_cpu {
            "rayon, one task a row, "
        } else {
            "tiles 256×256"
        };
        assert!(m.dispatch.contains(shape), "{:?}: {}", m.runner, m.dispatch);
        assert_eq!(m.samples_s.len(), c.repeats, "{} {:?}", c.name, m.runner);
        assert!(c.repeats >= 2 && c.repeats <= bench::MAX_REPEATS);
        assert!(m.median_s > 0.0 && m.rays_per_s.is_finite());
        let expected_rays = f64::from(c.width) * f64::from(c.height) / m.median_s;
        assert!((m.rays_per_s - expected_rays).abs() <= 1e-9 * expected_rays);
    }
    let agreement = |r| c.run(r).unwrap().agreement.unwrap();
    // The all-features kernel renders the same bits; the CPU reference within the GPU
    // tests' f32 bound; the hand-written kernel (built-ins, fused multiply-adds) nearly.
    let all = agreement(Runner::AllFeatures);
    assert_eq!(
        (all.hit_flips, all.max_abs),
        (0, 0.0),
        "{}: {all:?}",
        c.name
    );
    let cpu = agreement(Runner::Cpu);
    assert!(
        cpu.hit_flips == 0 && cpu.max_abs <= 2e-4,
        "{}: {cpu:?}",
        c.name
    );
    // The hand-written sphere kernel is a sphere tracer: it takes rays grazing a silhouette
    // within its hit epsilon as hits (near misses to the oracle: `examples/oracle_closeness`
    // on scaled-16 at 128×96 finds 80), where the generated kernel intersects the spheres
    // exactly; at these small sizes they are up to 2.5 % of the pixels. A wall of more than
    // MAX_TOP spheres is intersected exactly too (plan::spheres), and at 128×96 a wall of 256
    // is mostly silhouettes (a sphere some 8 pixels across): up to 10 % there. Both pictures
    // are right by the oracle (checked above, for every runner).
    let bound = if c.primitives <= sdfmarch::plan::march::MAX_TOP {
        2.5
    } else {
        10.0
    };
    let hand = agreement(Runner::HandWritten);
    assert!(hand.percent_differing() <= bound, "{}: {hand:?}", c.name);
    // So is the hand-written rust port (the same algorithms, in Rust's f32).
    let port = agreement(Runner::CpuPort);
    assert!(port.percent_differing() <= bound, "{}: {port:?}", c.name);
    let ratio = c.cpu_reference_over_port.expect("both cpu runners timed");
    let time = |r| c.run(r).unwrap().median_s;
    assert!((ratio - time(Runner::Cpu) / time(Runner::CpuPort)).abs() <= 1e-9 * ratio);
    assert!(
        c.coverage_percent > 5.0 && c.coverage_percent < 95.0,
        "{}",
        c.name
    );
}

/// The seed's compile measurement of the small bench: two runs of two render processes, the
/// first compiled, the second read what the first saved into `cache`; the parts add up.
fn check_compile(k: &bench::CompileReport, cache: &std::path::Path, mesa: bool) {
    // Two render processes: the first compiled, the second read what the first saved.
    assert_eq!(
        (k.cold_source, k.warm_source),
        (KernelSource::Compiled, KernelSource::Disk)
    );
    assert!(k.identical);
    assert!(k.warm_compile_s < k.cold_compile_s, "{k:?}");
    let sum = k.cold_compiler_startup_s + k.cold_compile_s + k.cold_pipeline_s + k.cold_warmup_s;
    assert!(
        (sum - k.cold_s).abs() < 1e-9 && k.cold_compiler_startup_s > 0.0,
        "{k:?}"
    );
    let sum = k.warm_compile_s + k.warm_pipeline_s + k.warm_warmup_s;
    assert!((sum - k.warm_s).abs() < 1e-9, "{k:?}");
    // After the device opened: pipeline and warm-up at least, the kernel's thread at most.
    for (after, total, pipe) in [
        (
            k.cold_after_device_s,
            k.cold_s,
            k.cold_pipeline_s + k.cold_warmup_s,
        ),
        (
            k.warm_after_device_s,
            k.warm_s,
            k.warm_pipeline_s + k.warm_warmup_s,
        ),
    ] {
        assert!(after >= pipe - 1e-9 && after <= total + 1e-9, "{k:?}");
    }
    // Two runs, each in its own folder: the figures are the lower middle of the runs', and
    // their parts (above) are that run's.
    assert_eq!((k.cold_runs_s.len(), k.warm_runs_s.len()), (2, 2), "{k:?}");
    let lower = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(
        (k.cold_s, k.warm_s),
        (lower(&k.cold_runs_s), lower(&k.warm_runs_s))
    );
    for run in ["seed-0", "seed-1"] {
        let kernels = cache.join(run).join("kernels").join("spirv");
        assert!(kernels.read_dir().unwrap().count() >= 1, "{run}");
        // The driver kept its shader cache in the run's folder, not in the machine's (where
        // the kernels of earlier runs could be waiting).
        if mesa {
            let driver = cache.join(run).join("driver").join("mesa_shader_cache");
            assert!(
                driver.read_dir().is_ok_and(|d| d.count() >= 1),
                "{run}: no shader cache of Mesa's in {}",
                driver.display()
            );
        }
    }
}

#[test]
fn a_small_bench_measures_every_runner_on_the_same_pictures() {
    let cache = tempfile::tempdir().unwrap();
    let spec = BenchSpec {
        seed_size: Some((48, 32)),
        // Large enough that the silhouettes (where a sphere tracer takes grazing rays within its
        // hit epsilon as hits and the exact intersection does not) stay under 2.5 % of the pixels.
        scaled_size: (128, 96),
        primitives: vec![1, 16, 256],
        repeats: 2,
        compile_runs: 2,
        // The oracle judges seed 48×32, 1 and 16 spheres at 64×48, 256 at 32×24.
        oracle_width: 64,
        gpu: options(),
        ..BenchSpec::default()
    };
    let mut heard = Vec::new();
    // The compile measurement's render processes: this package's binary.
    let process = bench::RenderProcess::new(env!("CARGO_BIN_EXE_sdfmarch"));
    let at = (&process, cache.path());
    let report = bench::run(&spec, at, &mut |w| heard.push(w.to_string())).unwrap();
    assert!(
        report.validation_problems.is_empty(),
        "{:#?}",
        report.validation_problems
    );
    let names: Vec<&str> = report.cases.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["seed", "scaled-1", "scaled-16", "scaled-256"]);
    for c in &report.cases {
        let runners: Vec<Runner> = c.runs.iter().map(|m| m.runner).collect();
        assert_eq!(
            runners,
            [
                Runner::Specialised,
                Runner::AllFeatures,
                Runner::Naive,
                Runner::Cpu,
                Runner::CpuPort,
                Runner::HandWritten
            ],
            "{}",
            c.name
        );
        check_case(c);
    }
    // Equal screen coverage across the scaled scenes (the spheres fill 38 % of the wall).
    let cov: Vec<f64> = report.cases[1..]
        .iter()
        .map(|c| c.coverage_percent)
        .collect();
    for c in &cov {
        assert!((c - cov[0]).abs() < 4.0, "coverage {cov:?}");
    }
    // The scaled scenes' rays that miss the wall are not marched.
    assert!(report.cases[1..].iter().all(|c| c.skipped_percent > 10.0));
    let k = report.compile.as_ref();
    let mesa = report.device.driver_name == "llvmpipe";
    check_compile(
        k.expect("the seed case measures compilation"),
        cache.path(),
        mesa,
    );
    // Every target this run can check is listed, with its verdict.
    let whats: Vec<&str> = report.targets.iter().map(|t| t.what.as_str()).collect();
    assert!(
        whats.contains(&"seed: vulkan specialised / cpu f32"),
        "{whats:?}"
    );
    assert!(whats.contains(&"scaled-1 (sphere only): specialised / all-features"));
    assert!(whats.contains(&"scaled-256: vulkan specialised / cpu f32"));
    for t in &report.targets {
        let holds = if t.at_least {
            t.value >= t.bound
        } else {
            t.value <= t.bound
        };
        assert_eq!(t.met, holds && t.wrong_pictures.is_empty(), "{t:?}");
        if t.what
            .ends_with("runners whose picture the oracle calls wrong")
        {
            assert!(t.met && t.value == 0.0, "{t:?}");
        }
    }
    let table = report.table();
    for needle in [
        "machine:",
        "device:",
        "compile (seed, scene to pipeline ready",
        "second render",
        "judged by the oracle at 64×48",
        "hand-written rust",
        "cpu reference / cpu port (median times",
        "targets:",
    ] {
        assert!(table.contains(needle), "{needle} missing from\n{table}");
    }
    let json: serde_json::Value = serde_json::from_str(&report.to_json()).unwrap();
    assert_eq!(json["cases"].as_array().unwrap().len(), 4);
    assert_eq!(json["cases"][0]["runs"][4]["runner"], "cpu-port");
    assert!(
        json["cases"][0]["cpu_reference_over_port"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    // With both cpu runners (tests/schemas.rs runs the bench without them).
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/docs/schema/bench.schema.json");
    let schema: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let errors: Vec<String> = validator
        .iter_errors(&json)
        .map(|e| e.to_string())
        .collect();
    assert!(errors.is_empty(), "{errors:#?}");
    assert!(heard.iter().any(|h| h.contains("hand-written")));
    assert!(heard.iter().any(|h| h.contains("judged by the oracle")));
}

#[test]
fn the_hand_written_sphere_kernel_draws_the_scaled_scenes() {
    let r = VulkanRenderer::new(&options()).unwrap();
    // 256 and 4096 spheres walk the kernel's BVH (bench::SPHERE_BVH_FROM), the others loop.
    for n in [1, 16, 256, 4096] {
        let (source, data) = bench::baseline_spheres(n).unwrap();
        assert_eq!(source.contains("#define SPHERE_BVH"), n >= 64, "{n}");
        let out =
            bench::render_source_once(r.context(), "baseline", &source, &data, 128, 96, [8, 8])
                .unwrap();
        let scene = bench::scaled_scene(n).unwrap();
        // Against the generated kernel's naive march, a sphere tracer as the baseline is (the
        // scene-aware one intersects the spheres exactly).
        let naive = VulkanSettings {
            variant: sdfmarch::render::Variant::Naive,
            ..VulkanSettings::default()
        };
        let reference = r
            .render(&scene, 128, 96, &naive, &mut |_, _| {})
            .unwrap()
            .frame;
        // Grazing rays within the tracer's hit epsilon (see above): at most 2.5 %. At 4096
        // spheres the hit epsilon (3e-3 at the wall) is a seventh of a sphere's radius, so
        // where along it each tracer stops moves normals and AO past the colour tolerance
        // (7 % of the pixels, measured); the surface is the same (0.2 % of the hits flip).
        let frame = out.render.to_frame();
        let a = Agreement::of(&frame, &reference);
        if n <= 256 {
            assert!(a.percent_differing() <= 2.5, "{n} spheres: {a:?}");
        } else {
            assert!(a.hit_flips * 200 <= a.pixels, "{n} spheres: {a:?}");
        }
        // The hand-written rust port (the same algorithms, the same tree) draws the same
        // picture up to rounding: measured 2.3e-5 at most, 1e-3 allowed.
        let port = Agreement::of(&frame, &bench::CpuPort::spheres(n).unwrap().render(128, 96));
        assert!(
            port.hit_flips == 0 && port.max_abs <= 1e-3,
            "{n} spheres, the port: {port:?}"
        );
        // The frame carries the scene's material ids, as the generated kernel's does (the
        // oracle calls a hit with another material wrong).
        let hits = (0..frame.len()).filter(|&i| frame.material[i] != sdfmarch::frame::NO_MATERIAL);
        assert!(
            hits.clone().count() > 100
                && hits
                    .clone()
                    .all(|i| reference.material[i] == sdfmarch::frame::NO_MATERIAL
                        || frame.material[i] == reference.material[i]),
            "{n} spheres: material ids differ"
        );
    }
    assert!(bench::baseline_spheres(15).is_none(), "not a square");
    // The BVH's walk takes the minimum of the same spheres' distances as the loop (bit for bit
    // in Rust: sphere_bvh's unit tests): the same picture up to how the driver contracts the
    // two kernels' arithmetic (measured: 3e-7 at most, on 10 % of the pixels; 1e-5 allowed).
    let frames = [false, true].map(|bvh| {
        let (source, data) = bench::baseline_spheres_with(256, bvh).unwrap();
        bench::render_source_once(r.context(), "baseline", &source, &data, 128, 96, [8, 8])
            .unwrap()
            .render
            .to_frame()
    });
    let a = Agreement::of(&frames[0], &frames[1]);
    assert!(
        a.hit_flips == 0 && a.max_abs <= 1e-5,
        "the BVH against the loop: {a:?}"
    );
    let report = sdfmarch::gpu::teardown(r.into_context());
    assert!(report.is_clean(), "{report}");
}

/// The hand-written rust port draws the seed and a scaled scene right by the oracle (near misses
/// at grazed silhouettes allowed: the sphere port is a sphere tracer), with the scenes' material
/// ids; without a device.
#[test]
fn the_cpu_port_draws_the_seed_and_the_scaled_scenes_right_by_the_oracle() {
    use sdfmarch::report::compare::OracleRender;
    let (w, h) = (64, 48);
    for (name, scene, port) in [
        ("seed", Scene::seed(), bench::CpuPort::Seed),
        (
            "scaled-16",
            bench::scaled_scene(16).unwrap(),
            bench::CpuPort::spheres(16).unwrap(),
        ),
    ] {
        let frame = port.render(w, h);
        let oracle = OracleRender::new(&scene, w, h).unwrap();
        let j = bench::judge_frame(&oracle, &scene, &frame);
        assert!(
            j.verdict != Verdict::Wrong && j.wrong == 0 && j.not_computed == 0,
            "{name}: {j:?}"
        );
        assert!(j.agree > j.pixels * 9 / 10, "{name}: {j:?}");
        let hits = frame.outcome_counts()[0];
        assert!(
            hits > frame.len() / 10 && hits < frame.len(),
            "{name}: {hits}"
        );
    }
    assert_eq!(bench::CpuPort::spheres(15), None, "not a square");
}

#[test]
fn bad_bench_specs_are_refused_before_any_work() {
    let bad = |f: &dyn Fn(&mut BenchSpec), needle: &str| {
        let mut spec = BenchSpec::default();
        f(&mut spec);
        let e = spec.validate().expect_err(needle).to_string();
        assert!(e.contains(needle), "{e}");
    };
    bad(&|s| s.repeats = 0, "repeats");
    bad(&|s| s.compile_runs = 0, "compile runs");
    bad(&|s| s.primitives = vec![1, 15], "15 primitives");
    bad(&|s| s.primitives = vec![0], "0 primitives");
    bad(&|s| s.scaled_size = (0, 10), "scaled size");
    bad(&|s| s.workgroup = [0, 8], "workgroup");
    bad(&|s| s.oracle_width = 0, "oracle width");
    bad(
        &|s| {
            s.seed_size = None;
            s.primitives.clear()
        },
        "nothing to measure",
    );
    assert!(BenchSpec::default().validate().is_ok());
}

/// A case whose runners took `times` seconds (specialised, all-features, cpu, hand-written).
fn timed_case(name: &str, times: [f64; 4]) -> bench::Case {
    let runners = [
        Runner::Specialised,
        Runner::AllFeatures,
        Runner::Cpu,
        Runner::HandWritten,
    ];
    bench::Case {
        name: name.into(),
        repeats: 1,
        primitives: 1,
        width: 100,
        height: 10,
        coverage_percent: 20.0,
        skipped_percent: 50.0,
        mean_steps: 3.0,
        cpu_reference_over_port: None,
        runs: runners
            .iter()
            .zip(times)
            .map(|(&runner, t)| bench::Measurement {
                runner,
                samples_s: vec![t],
                median_s: t,
                rays_per_s: 1000.0 / t,
                gpu_s: None,
                compile_s: None,
                pipeline_s: None,
                dispatch: runner.dispatch([256, 256], [8, 8]),
                agreement: None,
                oracle: None,
                not_computed: 0,
            })
            .collect(),
    }
}

/// An oracle judgement with `wrong` wrong and `near` near-miss pixels of 1000.
fn judgement(wrong: usize, near: usize) -> OracleJudgement {
    let verdict = if wrong > 1 {
        Verdict::Wrong
    } else if near > 0 {
        Verdict::Near
    } else {
        Verdict::Agree
    };
    OracleJudgement {
        width: 40,
        height: 25,
        pixels: 1000,
        agree: 1000 - wrong - near,
        near,
        wrong,
        colour_differ: 0,
        other_excused: 0,
        not_computed: 0,
        max_depth_error: 0.0,
        examples: Vec::new(),
        verdict,
    }
}

/// The targets are computed from the right cases and runners, with the right bounds, so the
/// verdicts the bench prints (and `--check` exits on) are the issue's.
#[test]
fn the_targets_compare_the_runners_the_issue_names() {
    let cases = [
        timed_case("seed", [0.30, 0.31, 3.0, 0.33]),
        timed_case("scaled-1", [0.010, 0.013, 0.02, 0.009]),
        timed_case("scaled-16", [0.020, 0.022, 0.2, 0.06]),
        timed_case("scaled-256", [0.1, 0.12, 0.2, 2.0]),
        timed_case("scaled-4096", [0.45, 0.6, 0.2, 17.0]),
    ];
    let mut cases = cases.to_vec();
    cases[3].primitives = 256;
    cases[4].primitives = 4096;
    let t = bench::targets(&cases);
    let get = |what: &str| {
        t.iter()
            .find(|x| x.what == what)
            .unwrap_or_else(|| panic!("no target '{what}' in {t:#?}"))
            .clone()
    };
    let close = |a: f64, b: f64| (a - b).abs() < 1e-9 * b.abs();
    let seed_hand = get("seed: specialised / hand-written");
    assert!(close(seed_hand.value, 0.33 / 0.30) && seed_hand.met);
    let one_hand = get("scaled-1: specialised / hand-written");
    assert!(close(one_hand.value, 0.009 / 0.010) && !one_hand.met);
    let cpu = get("seed: vulkan specialised / cpu f32");
    assert!(close(cpu.value, 10.0) && cpu.met && cpu.bound == 2.0);
    // lavapipe at least as fast as the CPU reference from 256 primitives up.
    let big = get("scaled-256: vulkan specialised / cpu f32");
    assert!(close(big.value, 2.0) && big.met && big.bound == 1.0);
    let huge = get("scaled-4096: vulkan specialised / cpu f32");
    assert!(close(huge.value, 0.2 / 0.45) && !huge.met && huge.bound == 1.0);
    let all = get("scaled-1 (sphere only): specialised / all-features");
    assert!(close(all.value, 1.3) && all.met && all.bound == 1.2);
    let cost = get("specialised time: scaled-4096 / scaled-16");
    assert!(close(cost.value, 22.5) && !cost.met && cost.bound == 10.0 && !cost.at_least);
    assert!(get("seed: runners whose picture the oracle calls wrong").met);
    // Without the cases a target needs, it is not listed (not counted as met).
    let t = bench::targets(&cases[1..2]);
    let whats: Vec<&str> = t.iter().map(|x| x.what.as_str()).collect();
    assert_eq!(
        whats,
        [
            "scaled-1: runners whose picture the oracle calls wrong",
            "scaled-1: specialised / hand-written",
            "scaled-1 (sphere only): specialised / all-features"
        ]
    );
    assert!(!whats.contains(&"scaled-1: vulkan specialised / cpu f32"));
}

/// A runner whose picture the oracle calls wrong fails its case, our own kernels too, and
/// every target that compares it is missed whatever its value; near misses fail nothing.
#[test]
fn a_runner_wrong_by_the_oracle_fails_its_case() {
    let mut seed = timed_case("seed", [0.30, 0.31, 3.0, 0.33]);
    let mut sixteen = timed_case("scaled-16", [0.020, 0.022, 0.2, 0.06]);
    let mut many = timed_case("scaled-4096", [0.1, 0.12, 0.2, 17.0]);
    many.primitives = 4096;
    for c in [&mut seed, &mut sixteen, &mut many] {
        for m in &mut c.runs {
            m.oracle = Some(judgement(0, 12));
        }
    }
    let right = bench::targets(&[seed.clone(), sixteen.clone(), many.clone()]);
    assert!(
        right.iter().all(|t| t.wrong_pictures.is_empty()),
        "near misses are no failure: {right:#?}"
    );
    assert!(
        right
            .iter()
            .find(|t| t.what == "seed: specialised / hand-written")
            .unwrap()
            .met
    );
    // The specialised kernel wrong on the seed, the hand-written one on 16 spheres.
    seed.runs[0].oracle = Some(judgement(30, 0));
    sixteen.runs[3].oracle = Some(judgement(30, 0));
    assert_eq!(seed.wrong(), [Runner::Specialised]);
    let t = bench::targets(&[seed, sixteen, many]);
    let get = |what: &str| t.iter().find(|x| x.what == what).unwrap();
    let failed = get("seed: runners whose picture the oracle calls wrong");
    assert!(!failed.met && failed.value == 1.0, "{failed:?}");
    assert_eq!(failed.wrong_pictures, ["seed: vulkan specialised"]);
    for what in [
        "seed: specialised / hand-written",
        "seed: vulkan specialised / cpu f32",
        "scaled-16: specialised / hand-written",
    ] {
        let x = get(what);
        assert!(
            !x.met && x.value >= x.bound && !x.wrong_pictures.is_empty(),
            "{x:?}"
        );
    }
    assert!(
        get("scaled-16: runners whose picture the oracle calls wrong").wrong_pictures
            == ["scaled-16: hand-written glsl"]
    );
    // The hand-written rust port is judged like every runner: a wrong picture fails its case.
    let mut one = timed_case("scaled-1", [0.010, 0.013, 0.02, 0.009]);
    let mut port = one.runs[2].clone();
    port.runner = Runner::CpuPort;
    port.oracle = Some(judgement(30, 0));
    one.runs.push(port);
    assert_eq!(one.wrong(), [Runner::CpuPort]);
    let t = bench::targets(&[one]);
    let failed = &t[0];
    assert!(
        failed.what == "scaled-1: runners whose picture the oracle calls wrong"
            && !failed.met
            && failed.wrong_pictures == ["scaled-1: hand-written rust"],
        "{failed:?}"
    );
    // 4096 against 16 compares the specialised kernels only: right in both.
    let cost = get("specialised time: scaled-4096 / scaled-16");
    assert!(cost.met && cost.wrong_pictures.is_empty(), "{cost:?}");
}
