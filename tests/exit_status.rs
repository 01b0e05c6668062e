//! One exit-status scheme for every command (`src/cli/exit.rs`): 0 done, 1 a check failed, 2
//! the tool failed, 3 validation problems. Each command that checks is run once to pass (or to
//! fail its check, where the check can be made to fail on any machine) and once to fail as a
//! tool; `compare`'s 0/1/2 are in tests/compare.rs and tests/compare_sides.rs, `profile`'s and
//! `compare`'s 1 for pixels a driver did not compute in tests/loop_limit.rs.

use std::path::Path;
use std::process::{Command, Output, Stdio};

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

/// `sdfmarch ARGS` in `dir` with its standard output and error given, caches in `dir`.
fn run_with(dir: &Path, args: &[&str], stdout: Stdio, stderr: Stdio) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sdfmarch"))
        .args(args)
        .current_dir(dir)
        .env("SDFMARCH_CACHE_DIR", dir.join(".cache"))
        .stdin(Stdio::null())
        .stdout(stdout)
        .stderr(stderr)
        .output()
        .expect("run sdfmarch")
}

/// A pipe whose reader is already closed: writing to it fails with a broken pipe.
fn closed_pipe() -> Stdio {
    let (reader, writer) = rustix::pipe::pipe().expect("a pipe");
    drop(reader);
    writer.into()
}

fn dev_full() -> Stdio {
    std::fs::OpenOptions::new()
        .write(true)
        .open("/dev/full")
        .expect("/dev/full")
        .into()
}

/// Nothing the commands print can panic (status 101): a full standard output is the tool's
/// failure (2) with a message, a closed one (`| head` gone) ends quietly with 141, and a
/// standard error that cannot be written is ignored.
#[test]
fn an_unwritable_standard_output_or_error_is_never_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let commands: &[&[&str]] = &[
        &["info"],
        &["render", "--size", "16x12", "-o", "a.png"],
        &[
            "render",
            "--size",
            "16x12",
            "--backend",
            "cpu",
            "-o",
            "b.png",
        ],
        &["render", "--size", "16x12", "-o", "-"],
        &["render", "--size", "16x12", "-o", "c.png", "--json", "-"],
        &["render", "--size", "16x12", "-o", "c.exr", "--frame", "-"],
        &[
            "stability",
            "--cpu-only",
            "--size",
            "16x12",
            "--case",
            "stiff/twist_l20",
        ],
        &["probe"],
        &["devices"],
    ];
    for args in commands {
        let o = run_with(d, args, dev_full(), Stdio::piped());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?} > /dev/full: {err}");
        assert!(!err.contains("panicked"), "{args:?} > /dev/full: {err}");
        assert!(
            err.contains("No space left on device"),
            "{args:?} > /dev/full should say why: {err}"
        );
        let o = run_with(d, args, closed_pipe(), Stdio::piped());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(141), "{args:?} | (closed): {err}");
        assert!(
            !err.contains("panicked") && !err.contains("error:"),
            "{args:?} | (closed) ends quietly: {err}"
        );
    }
    let o = run_with(d, &["info"], dev_full(), Stdio::piped());
    assert!(
        text(&o).contains("error: cannot write to the standard output: No space left"),
        "{}",
        text(&o)
    );
    // The standard error full: what cannot be said is left unsaid.
    for args in [
        &["render", "--size", "16x12", "-o", "c.png", "--json", "-"][..],
        &["render", "--size", "16x12", "-o", "-"],
        &["render", "missing.ron"],
    ] {
        let o = run_with(d, args, Stdio::piped(), dev_full());
        let want = if args.contains(&"missing.ron") { 2 } else { 0 };
        assert_eq!(o.status.code(), Some(want), "{args:?} 2>/dev/full");
    }
}
