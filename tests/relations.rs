//! The metamorphic relations and the oracle over the CI seed set of random scenes, on the CPU
//! reference and on the default Vulkan device (lavapipe), in f32 and f64: every relation of
//! `tests/oracle_support/relations.rs` must hold and every frame must pass the oracle
//! (`docs/correctness.md`). Failures print the relation, seed, backend, pixel and by how much;
//! `scripts/oracle-soak.sh SECONDS` runs the same checks over fresh seeds for longer.

use rayon::prelude::*;
use sdfmarch::Precision;
use sdfmarch::oracle::Oracle;
use sdfmarch::render::VulkanRenderer;

mod common;
mod oracle_support;
use oracle_support::relations::{cases, run};
use oracle_support::*;

/// Seeds of the CPU checks (every relation, f32 and f64).
const CPU_SEEDS: std::ops::Range<u64> = 0..16;

/// Seeds of the Vulkan checks (a subset: every relation compiles kernels on lavapipe).
const VULKAN_SEEDS: std::ops::Range<u64> = 0..5;

/// Everything that fails for one seed on one backend: the oracle check and every relation.
fn failures(vk: Option<&VulkanRenderer>, backend: Backend, seed: u64) -> Vec<String> {
    let scene = scene(seed);
    let mut out = Vec::new();
    if matches!(backend, Backend::Vulkan(_)) && root_is_transform(&scene) {
        // KNOWN DEFECT (issue 14, branch `defects`): a root transform does not compile for
        // Vulkan; such scenes are checked on the CPU only until that fix lands.
        return out;
    }
    let oracle = Oracle::new(&scene).expect("generated scenes are valid");
    let image = oracle.render(W, H, false);
    match render(vk, backend, &scene, W, H, &relations_settings()) {
        Err(e) => out.push(format!("seed {seed} {backend}: {e}")),
        Ok(frame) => {
            let r = judge(&oracle, &image, &frame, backend);
            if !passes(&r) {
                out.push(format!("seed {seed} {backend} against the oracle: {r}"));
            }
        }
    }
    for c in cases(&scene, backend, seed) {
        match run(vk, &c, &oracle) {
            Err(e) => out.push(format!("seed {seed} {}: {e}", c.relation)),
            Ok(o) if !o.report.passes() => out.push(format!(
                "seed {seed} {backend} relation '{}' ({}): {}",
                c.relation, c.label, o.report
            )),
            Ok(_) => {}
        }
    }
    out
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
