//! One exit-status scheme for every command (`src/cli/exit.rs`): 0 done, 1 a check failed, 2
//! the tool failed, 3 validation problems. Each command that checks is run once to pass (or to
//! fail its check, where the check can be made to fail on any machine) and once to fail as a
//! tool; `compare`'s 0/1/2 are in tests/compare.rs and tests/compare_sides.rs, `profile`'s and
//! `compare`'s 1 for pixels a driver did not compute in tests/loop_limit.rs.

use std::path::Path;
use std::process::Output;

mod common;
use common::output_text as text;

fn sdfmarch(dir: &Path, args: &[&str]) -> Output {
    common::run_sdfmarch(dir, args, &[("SDFMARCH_VALIDATION", "1".as_ref())])
}

fn assert_code(dir: &Path, args: &[&str], code: i32, says: &str) -> String {
    let o = sdfmarch(dir, args);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(code), "{args:?}:\n{t}");
    assert!(t.contains(says), "{args:?} should say '{says}':\n{t}");
    t
}

#[test]
fn probe_passes_on_a_conformant_device_and_fails_as_a_tool_on_bad_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let t = assert_code(d, &["probe", "--check", "--json", "p.json"], 0, "probe of ");
    // lavapipe's builtins are within the specification (docs/probe.md).
    assert!(
        t.contains("every measured builtin is within the specification"),
        "{t}"
    );
    let j: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("p.json")).unwrap()).unwrap();
    let rows = j["rows"].as_array().unwrap();
    for b in [
        "sin",
        "cos",
        "pow",
        "exp",
        "log",
        "sqrt",
        "inversesqrt",
        "x / y",
        "normalize",
    ] {
        assert!(rows.iter().any(|r| r["builtin"] == b), "probe measures {b}");
    }
    assert!(
        j["contraction"]["precise_fused"] == 0,
        "{}",
        j["contraction"]
    );
    assert_code(d, &["probe", "--json", "no/such/dir/p.json"], 2, "--json");
    assert_code(d, &["probe", "--device", "no-such-gpu"], 2, "no-such-gpu");
}

#[test]
fn a_failed_check_is_1_and_a_failed_tool_is_2() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // render: an error of the tool.
    assert_code(d, &["render", "missing.ron"], 2, "missing.ron");
    // stability: a case that does not exist is the tool's failure; one that runs passes or
    // fails its properties, never 2.
    assert_code(
        d,
        &["stability", "--cpu-only", "--case", "no-such-case"],
        2,
        "no case matches",
    );
    // bench: bad arguments are 2; a missed target under --check is 1 (the run is too small to
    // meet the targets on a CPU device, or meets them: either way not 2).
    assert_code(d, &["bench", "--repeats", "0"], 2, "repeats");
    let o = sdfmarch(
        d,
        &[
            "bench",
            "--check",
            "--no-cpu",
            "--no-seed",
            "--primitives",
            "1",
            "--scaled-size",
            "16x12",
            "--repeats",
            "1",
        ],
    );
    let t = text(&o);
    match o.status.code() {
        Some(0) => assert!(!t.contains("MISSED"), "{t}"),
        Some(1) => assert!(t.contains("MISSED") && t.contains("targets missed"), "{t}"),
        c => panic!("bench --check exited {c:?}:\n{t}"),
    }
    // tradeoff: bad values fail before any render.
    assert_code(d, &["tradeoff", "--steps", "0"], 2, "--steps");
    // profile: a workgroup the device refuses is the tool's failure.
    assert_code(
        d,
        &[
            "profile",
            "--size",
            "8x8",
            "--workgroups",
            "4096x4096",
            "-o",
            "p",
        ],
        2,
        "4096",
    );
    // clap's usage errors are 2 as well.
    assert_code(d, &["compare", "--no-such-flag"], 2, "--no-such-flag");
}
