//! Adversarial checks (issue 17): bad input, faults and concurrent use. Each numbered item of
//! the issue has tests here that failed before the fix (docs/robustness.md lists them):
//!
//! - `cache`: 1 (the SPIR-V and pipeline caches are verified, a bad entry is rebuilt) and 5 (an
//!   unusable cache folder or tuning entry is skipped with a warning; `profile --save` locks);
//! - `files`: 2 (compare's scratch folders), 3 (temporaries never follow links, special files
//!   are written in place, `-` is stdout), 7 (signals) and 8 (every output checked first);
//! - `input`: 4 (`--emit` takes one value), 6 (bounded input) and 9 (one depth limit, values the
//!   precision loses, BOM, CPU-only flags, `--fence-timeout`, the loader's variables).
//!
//! Every command runs under the validation layer with its caches in the test's folder; images
//! are tiny, waits are bounded.

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

#[path = "common/mod.rs"]
mod common;

#[path = "adversarial/cache.rs"]
mod cache;
#[path = "adversarial/files.rs"]
mod files;
#[path = "adversarial/input.rs"]
mod input;

/// The text of a command's output.
fn text(o: &Output) -> String {
    common::output_text(o)
}

/// `sdfmarch` in `dir` with validation on and the caches in `dir/.cache`.
fn command(dir: &Path, args: &[&str]) -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_sdfmarch"));
    c.args(args)
        .current_dir(dir)
        .env("SDFMARCH_VALIDATION", "1")
        .env("SDFMARCH_CACHE_DIR", dir.join(".cache"))
        .stdin(Stdio::null());
    c
}

/// Runs `sdfmarch` in `dir` (see [`command`]) to its end, killed after `limit`.
fn run_for(dir: &Path, args: &[&str], env: &[(&str, &str)], limit: Duration) -> Output {
    let mut c = command(dir, args);
    c.envs(env.iter().copied())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = c.spawn().expect("start sdfmarch");
    wait_bounded(child, limit, &format!("sdfmarch {}", args.join(" ")))
}

/// Runs `sdfmarch` in `dir` to its end (at most two minutes).
fn run(dir: &Path, args: &[&str]) -> Output {
    run_for(dir, args, &[], Duration::from_secs(120))
}

/// Waits for a child at most `limit`; a child still running then is killed and the test fails.
fn wait_bounded(mut child: Child, limit: Duration, what: &str) -> Output {
    let start = Instant::now();
    loop {
        if child.try_wait().expect("wait").is_some() {
            return child.wait_with_output().expect("collect output");
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let o = child.wait_with_output().expect("collect output");
            panic!("{what} still ran after {limit:?} (killed): {}", text(&o));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// Asserts that a command failed with the error status (2) and that its message contains every
/// one of `needles`.
#[track_caller]
fn assert_error(o: &Output, needles: &[&str]) {
    let t = text(o);
    assert_eq!(o.status.code(), Some(2), "expected exit status 2: {t}");
    for n in needles {
        assert!(t.contains(n), "the message lacks '{n}': {t}");
    }
}

/// Asserts success.
#[track_caller]
fn assert_ok(o: &Output) {
    assert!(o.status.success(), "{}: {}", o.status, text(o));
}

/// A shipped scene's path.
fn scene_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
}

/// The pixels of an image file.
fn pixels(path: &Path) -> Vec<u8> {
    image::open(path)
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
        .to_rgb8()
        .into_raw()
}

/// The names in a folder, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// Starts `sdfmarch` with the stall hook on the file `name` and returns it once it says it is
/// stalling before the rename (its stderr up to then in the second value). Fails when the
/// process ends without stalling.
#[allow(clippy::zombie_processes)] // the child is returned, for the caller to wait on
fn start_stalled(dir: &Path, args: &[&str], name: &str, ms: u64) -> (Child, String) {
    let mut c = command(dir, args);
    c.env("SDFMARCH_STALL_BEFORE_RENAME", format!("{name}:{ms}"))
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    let mut child = c.spawn().expect("start sdfmarch");
    let mut err = BufReader::new(child.stderr.take().expect("stderr"));
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        let n = err.read_line(&mut line).expect("read stderr");
        seen.push_str(&line);
        if n == 0 {
            let status = child.wait().expect("wait");
            panic!(
                "sdfmarch {} never stalled before renaming {name} ({status}): {seen}",
                args.join(" ")
            );
        }
        if line.starts_with("stalling ") {
            // Keep draining stderr so the child never blocks on a full pipe.
            std::thread::spawn(move || std::io::copy(&mut err, &mut std::io::sink()));
            return (child, seen);
        }
    }
}
