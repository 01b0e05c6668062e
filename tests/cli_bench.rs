//! The command line of `sdfmarch bench`: its defaults, bad values refused with a clear message,
//! and a tiny run's report.

mod common;
use common::output_text as text;
use common::run_validated as sdfmarch;

#[test]
fn bench_refuses_bad_values_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["bench", "--primitives", "1,15"], "15 primitives"),
        (vec!["bench", "--repeats", "0"], "repeats"),
        (vec!["bench", "--compile-runs", "0"], "compile runs"),
        (vec!["bench", "--size", "0x10"], "at least 1"),
        (
            vec![
                "bench",
                "--workgroup",
                "4096x4096",
                "--no-cpu",
                "--primitives",
                "1",
                "--no-seed",
            ],
            "workgroup",
        ),
        (vec!["bench", "--json", "/nonexistent-dir/x.json"], "x.json"),
    ] {
        common::assert_refused(dir.path(), &args, needle);
    }
}

#[test]
fn a_tiny_bench_run_prints_the_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(
        dir.path(),
        &[
            "bench",
            "--size",
            "32x24",
            "--scaled-size",
            "32x24",
            "--primitives",
            "1",
            "--repeats",
            "1",
            "--compile-runs",
            "2",
            "--json",
            "b.json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in [
        "machine:",
        "device:",
        "vulkan specialised",
        "hand-written glsl",
        "cpu f32",
        "compile (seed",
        "the median of 2 runs (min / median / max",
        "validation: 0 warnings or errors",
    ] {
        assert!(t.contains(needle), "{needle}: {t}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("b.json")).unwrap()).unwrap();
    assert_eq!(json["cases"].as_array().unwrap().len(), 2);
    for c in [&json["compile"], &json["compile_scaled"][0]] {
        assert_eq!(c["cold_runs_s"].as_array().unwrap().len(), 2, "{c}");
        assert_eq!(c["warm_runs_s"].as_array().unwrap().len(), 2, "{c}");
    }
    // Not on a terminal, the progress is one line per step of the run (case or compile), not
    // one per timed render.
    let err = String::from_utf8_lossy(&o.stderr);
    let steps: Vec<&str> = err
        .lines()
        .filter(|l| {
            l.starts_with("seed:") || l.starts_with("scaled-1:") || l.starts_with("compile:")
        })
        .collect();
    assert_eq!(steps.len(), 3, "{err}");
}

#[test]
fn bench_defaults_are_the_seed_at_1024x768_and_1_16_256_4096_primitives() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["bench", "--help"]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in ["[default: 1024x768]", "[default: 1,16,256,4096]"] {
        assert!(t.contains(needle), "'{needle}' missing from\n{t}");
    }
    let spec = sdfmarch::report::bench::BenchSpec::default();
    assert_eq!(spec.seed_size, Some((1024, 768)));
    assert_eq!(spec.primitives, [1, 16, 256, 4096]);
}
