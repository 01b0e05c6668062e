//! The metamorphic relations and the oracle over the CI seed set of random scenes, on the CPU
//! reference and on the default Vulkan device (lavapipe), in f32 and f64: every relation of
//! `tests/oracle_support/relations.rs` must hold and every frame must pass the oracle
//! (`docs/correctness.md`). Failures print the relation, seed, backend, pixel and by how much;
//! `scripts/oracle-soak.sh SECONDS` runs the same checks over fresh seeds for longer.

use rayon::prelude::*;
use sdfmarch::Precision;
use sdfmarch::oracle::Oracle;
use sdfmarch::render::VulkanRenderer;
use sdfmarch::scene::Scene;

mod common;
mod oracle_support;
use oracle_support::relations::{cases, run};
use oracle_support::*;

/// Seeds of the CPU checks (every relation, f32 and f64).
const CPU_SEEDS: std::ops::Range<u64> = 0..24;

/// Seeds of the Vulkan checks (a subset: every relation compiles kernels on lavapipe).
const VULKAN_SEEDS: std::ops::Range<u64> = 0..5;

/// Every shipped scene: `scenes/`, `scenes/stiff/`, `scenes/extreme/`.
fn shipped() -> Vec<(String, Scene)> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    let mut all = common::scenes_in(&root);
    for sub in ["stiff", "extreme"] {
        all.extend(
            common::scenes_in(&root.join(sub))
                .into_iter()
                .map(|(n, s)| (format!("{sub}/{n}"), s)),
        );
    }
    all
}

/// Rays out of steps allowed in a shipped scene (share of the pixels): `extreme/grazing_plane`
/// is built to spend the step budget near its horizon (2.1 % of the pixels at 48 × 36).
const SHIPPED_STEPS_SHARE: f64 = 0.03;

/// Everything that fails for one seed on one backend: the oracle check and every relation.
fn failures(vk: Option<&VulkanRenderer>, backend: Backend, seed: u64) -> Vec<String> {
    failures_of(
        vk,
        backend,
        &format!("seed {seed}"),
        &scene(seed),
        seed,
        STEPS_SHARE,
    )
}

/// [`failures`] of a named scene (`seed` seeds the relations' choices).
fn failures_of(
    vk: Option<&VulkanRenderer>,
    backend: Backend,
    name: &str,
    scene: &Scene,
    seed: u64,
    steps_share: f64,
) -> Vec<String> {
    let mut out = Vec::new();
    let oracle = Oracle::new(scene).expect("the scenes are valid");
    let image = oracle.render(W, H, false);
    match render(vk, backend, scene, W, H, &relations_settings()) {
        Err(e) => out.push(format!("{name} {backend}: {e}")),
        Ok(frame) => {
            let r = judge(&oracle, &image, &frame, backend);
            if !r.passes((r.pixels as f64 * steps_share) as usize) {
                out.push(format!("{name} {backend} against the oracle: {r}"));
            }
        }
    }
    for c in cases(scene, backend, seed) {
        match run(vk, &c, &oracle, &image) {
            Err(e) => out.push(format!("{name} {}: {e}", c.relation)),
            Ok(o) => {
                measure(c.relation, &o.report);
                if !o.report.passes() {
                    out.push(format!(
                        "{name} {backend} relation '{}' ({}): {}",
                        c.relation, c.label, o.report
                    ));
                }
            }
        }
    }
    out
}

/// What the relations measured: per relation, cases, largest depth difference, flips, excused
/// pixels (printed by [`print_measured`]).
static MEASURED: std::sync::Mutex<std::collections::BTreeMap<&'static str, Measured>> =
    std::sync::Mutex::new(std::collections::BTreeMap::new());

/// Cases, largest depth difference, flips, excused pixels.
type Measured = (usize, f64, usize, usize);

fn measure(relation: &'static str, r: &sdfmarch::oracle::relate::RelationReport) {
    let mut m = MEASURED.lock().expect("measurements");
    let e = m.entry(relation).or_insert((0, 0.0, 0, 0));
    e.0 += 1;
    e.1 = e.1.max(r.max_depth_diff);
    e.2 += r.flips;
    e.3 += r.excused;
}

fn print_measured(what: &str) {
    let m = MEASURED.lock().expect("measurements");
    eprintln!("{what}: relation, cases, largest depth difference, flips, excused pixels");
    for (rel, (n, d, f, e)) in m.iter() {
        eprintln!("  {rel:32} {n:5} {d:10.3e} {f:6} {e:6}");
    }
}

fn relations_settings() -> sdfmarch::render::VulkanSettings {
    sdfmarch::render::VulkanSettings {
        tile: [32, 32],
        ..Default::default()
    }
}

fn assert_none(failures: Vec<String>) {
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

#[test]
fn cpu_relations_and_oracle_hold_over_the_ci_seeds() {
    let all: Vec<String> = CPU_SEEDS
        .into_par_iter()
        .flat_map_iter(|seed| {
            [Precision::F32, Precision::F64]
                .into_iter()
                .flat_map(move |p| failures(None, Backend::Cpu(p), seed))
        })
        .collect();
    print_measured("CPU, CI seeds (with whatever else ran in this process)");
    assert_none(all);
}

#[test]
fn vulkan_relations_and_oracle_hold_over_the_ci_seeds() {
    let vk = common::renderer();
    let mut all = Vec::new();
    for seed in VULKAN_SEEDS {
        for p in [Precision::F32, Precision::F64] {
            all.extend(failures(Some(&vk), Backend::Vulkan(p), seed));
        }
    }
    let report = sdfmarch::gpu::teardown(vk.into_context());
    assert!(report.is_clean(), "teardown: {report}");
    assert_none(all);
}

#[test]
fn shipped_scenes_hold_every_relation_on_the_cpu() {
    let all: Vec<String> = shipped()
        .into_par_iter()
        .enumerate()
        .flat_map_iter(|(i, (name, scene))| {
            [Precision::F32, Precision::F64]
                .into_iter()
                .flat_map(move |p| {
                    failures_of(
                        None,
                        Backend::Cpu(p),
                        &name,
                        &scene,
                        i as u64,
                        SHIPPED_STEPS_SHARE,
                    )
                })
        })
        .collect();
    assert_none(all);
}

/// Every shipped scene against the oracle on Vulkan, f32 and f64 (the relations of every
/// shipped scene on Vulkan compile some 20 kernels each: `scripts/oracle-soak.sh` runs them,
/// [`shipped_scenes_hold_every_relation_on_vulkan`]).
#[test]
fn shipped_scenes_pass_the_oracle_on_vulkan() {
    let vk = common::renderer();
    let mut all = Vec::new();
    for (name, scene) in shipped() {
        let oracle = Oracle::new(&scene).unwrap();
        let image = oracle.render(W, H, false);
        for p in [Precision::F32, Precision::F64] {
            let b = Backend::Vulkan(p);
            // A scene with values this precision loses (stiff/smooth_k_small's k = 1e-40 in
            // f32) is refused by the renderer, as by the command line: nothing to judge.
            if let Err(e) = scene.check_precision(p) {
                eprintln!("{name} {b}: refused, as it should be: {e}");
                continue;
            }
            match render(Some(&vk), b, &scene, W, H, &relations_settings()) {
                Err(e) => all.push(format!("{name} {b}: {e}")),
                Ok(f) => {
                    let r = judge(&oracle, &image, &f, b);
                    if !r.passes((r.pixels as f64 * SHIPPED_STEPS_SHARE) as usize) {
                        all.push(format!("{name} {b}: {r}"));
                    }
                }
            }
        }
    }
    let report = sdfmarch::gpu::teardown(vk.into_context());
    assert!(report.is_clean(), "teardown: {report}");
    assert_none(all);
}

/// Every relation of every shipped scene on Vulkan, f32 and f64 (long: run by
/// `scripts/oracle-soak.sh`).
#[test]
#[ignore]
fn shipped_scenes_hold_every_relation_on_vulkan() {
    let vk = common::renderer();
    let mut all = Vec::new();
    for (i, (name, scene)) in shipped().into_iter().enumerate() {
        for p in [Precision::F32, Precision::F64] {
            if let Err(e) = scene.check_precision(p) {
                eprintln!(
                    "{name} {}: refused, as it should be: {e}",
                    Backend::Vulkan(p)
                );
                continue;
            }
            all.extend(failures_of(
                Some(&vk),
                Backend::Vulkan(p),
                &name,
                &scene,
                i as u64,
                SHIPPED_STEPS_SHARE,
            ));
        }
    }
    let report = sdfmarch::gpu::teardown(vk.into_context());
    assert!(report.is_clean(), "teardown: {report}");
    assert_none(all);
}

/// Seconds of the soak ([`soak`]): `SDFMARCH_SOAK_SECONDS`.
fn soak_seconds() -> u64 {
    std::env::var("SDFMARCH_SOAK_SECONDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(60)
}

/// Reduces a failing scene (`fails` re-checks a candidate) and saves it with its seed and the
/// failure to `target/oracle-soak/seed-N.ron`; returns the path.
fn save_reduced(seed: u64, scene: &Scene, failure: &str, fails: &dyn Fn(&Scene) -> bool) -> String {
    let reduced = sdfmarch::oracle::reduce::reduce(scene, fails, 200);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("target/oracle-soak");
    std::fs::create_dir_all(&dir).expect("create target/oracle-soak");
    let path = dir.join(format!("seed-{seed}.ron"));
    let comment: String = failure
        .lines()
        .take(6)
        .map(|l| format!("// {l}\n"))
        .collect();
    let text = format!(
        "// Random scene seed {seed} (oracle::scenes::random_scene, default profile), reduced.\n{comment}{}\n",
        reduced.to_ron()
    );
    std::fs::write(&path, text).expect("write the reduced scene");
    path.display().to_string()
}

/// The soak: fresh random seeds from `SDFMARCH_SOAK_START` (default 10000) for
/// `SDFMARCH_SOAK_SECONDS`: every seed through the oracle and every relation on the CPU (f32,
/// f64), every fourth also on Vulkan (f32, f64). Failing scenes are reduced and saved to
/// `target/oracle-soak/` (add them to `tests/oracle-regressions/` once fixed). Run by
/// `scripts/oracle-soak.sh SECONDS`.
#[test]
#[ignore]
fn soak() {
    let start_seed: u64 = std::env::var("SDFMARCH_SOAK_START")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000);
    let budget = std::time::Duration::from_secs(soak_seconds());
    let vk = common::renderer();
    let started = std::time::Instant::now();
    let (mut seed, mut scenes, mut vulkan_scenes) = (start_seed, 0u64, 0u64);
    let mut failed = Vec::new();
    while started.elapsed() < budget {
        // A batch of CPU seeds in parallel, then one of them on Vulkan.
        let batch: Vec<u64> = (seed..seed + 8).collect();
        seed += 8;
        let cpu: Vec<(u64, Vec<String>)> = batch
            .par_iter()
            .map(|&s| {
                let f = [Precision::F32, Precision::F64]
                    .into_iter()
                    .flat_map(|p| failures(None, Backend::Cpu(p), s))
                    .collect();
                (s, f)
            })
            .collect();
        scenes += batch.len() as u64;
        for (s, f) in cpu {
            if !f.is_empty() {
                let text = f.join("\n");
                let fails = |c: &Scene| {
                    [Precision::F32, Precision::F64].into_iter().any(|p| {
                        !failures_of(None, Backend::Cpu(p), "reduced", c, s, STEPS_SHARE).is_empty()
                    })
                };
                let path = save_reduced(s, &scene(s), &text, &fails);
                eprintln!("FAIL seed {s} (saved {path}):\n{text}");
                failed.push(s);
            }
        }
        for &s in batch.iter().step_by(4) {
            let f: Vec<String> = [Precision::F32, Precision::F64]
                .into_iter()
                .flat_map(|p| failures(Some(&vk), Backend::Vulkan(p), s))
                .collect();
            vulkan_scenes += 1;
            if !f.is_empty() {
                let text = f.join("\n");
                eprintln!("FAIL seed {s} on Vulkan:\n{text}");
                failed.push(s);
            }
        }
        eprintln!(
            "soak: {:.0} s, seeds {start_seed}..{seed}: {scenes} scenes on the CPU, {vulkan_scenes} \
             on Vulkan, {} failing",
            started.elapsed().as_secs_f64(),
            failed.len()
        );
    }
    let report = sdfmarch::gpu::teardown(vk.into_context());
    assert!(report.is_clean(), "teardown: {report}");
    print_measured("soak");
    eprintln!(
        "soak done: {:.0} s, seeds {start_seed}..{seed}, {scenes} scenes on the CPU (f32, f64), \
         {vulkan_scenes} on Vulkan (f32, f64), {} failures {failed:?}",
        started.elapsed().as_secs_f64(),
        failed.len()
    );
    assert!(failed.is_empty(), "failing seeds: {failed:?}");
}
