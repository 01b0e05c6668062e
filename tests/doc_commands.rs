//! Every `sdfmarch ...` command shown in README.md and docs/*.md runs as shown (the binary's
//! own test, `every_command_shown_in_the_docs_parses`, checks that all of them parse). The
//! cheap commands — `render`, `info`, `devices`, `merge` (of the shards rendered by the
//! commands shown before it, in order), `--help`, and `compare` between the default
//! Vulkan device and the CPU — run for real in a scratch folder that has the repository's
//! `scenes/`, with `--size` cut to at most 64×48 (a render of that size is enough to show the
//! command works); a command the docs show failing (an `error:` line follows it) must fail
//! with status 2 and an error message, any other must exit 0 (or 1 for `compare`, whose
//! thresholds may fail at a size the docs did not use). The others (bench, profile, tradeoff,
//! stability, probe, compare with driver files) take minutes at their shown sizes: the parse
//! test covers them, and each report's own tests run it small.

use std::path::Path;

mod common;
use common::doc_commands::{DocCommand, doc_commands};
use common::output_text as text;

/// Whether the test runs `c` (see the module's docs).
fn runs(c: &DocCommand) -> bool {
    let sub = c.args.first().map(String::as_str).unwrap_or("");
    if c.args.iter().any(|a| a == "--help" || a == "-h") {
        return true;
    }
    match sub {
        "render" | "info" | "devices" | "merge" => true,
        "compare" => c
            .args
            .iter()
            .all(|a| !["icd:", "file:", "env:"].iter().any(|s| a.contains(s))),
        _ => false,
    }
}

/// `c`'s arguments with any `--size WxH` cut to at most 64×48.
fn small(c: &DocCommand) -> Vec<String> {
    let mut args = c.args.clone();
    for i in 1..args.len() {
        if args[i - 1] == "--size" {
            let (w, h) = args[i].split_once('x').unwrap_or(("64", "48"));
            let cut = |v: &str, max: u32| v.parse::<u32>().map_or(max, |v| v.min(max));
            args[i] = format!("{}x{}", cut(w, 64), cut(h, 48));
        }
    }
    if args.first().is_some_and(|s| s == "render") && !args.iter().any(|a| a == "--size") {
        args.extend(["--size".into(), "64x48".into()]);
    }
    args
}

#[test]
fn every_cheap_command_shown_in_the_docs_runs() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    std::os::unix::fs::symlink(root.join("scenes"), dir.path().join("scenes")).unwrap();
    let cache = dir.path().join(".cache");
    let env = [
        ("SDFMARCH_VALIDATION", "1".as_ref()),
        ("SDFMARCH_CACHE_DIR", cache.as_os_str()),
    ];
    let mut ran = 0;
    let mut bad = Vec::new();
    for c in doc_commands(root).iter().filter(|c| runs(c)) {
        let args = small(c);
        let argv: Vec<&str> = args.iter().map(String::as_str).collect();
        let o = common::run_sdfmarch(dir.path(), &argv, &env);
        let code = o.status.code();
        let ok = if c.fails {
            code == Some(2) && text(&o).contains("error: ")
        } else {
            code == Some(0) || (argv[0] == "compare" && code == Some(1))
        };
        if !ok {
            bad.push(format!(
                "{}: sdfmarch {} exited {code:?} (expected {}):\n{}",
                c.place,
                args.join(" "),
                if c.fails { "2 with an error" } else { "0" },
                text(&o)
            ));
        }
        ran += 1;
    }
    assert!(ran >= 10, "only {ran} commands of the docs ran");
    assert!(bad.is_empty(), "{}", bad.join("\n\n"));
}

/// The README's `profile` command runs as shown, at its own size (a few renders of 97×61).
#[test]
fn the_readmes_profile_command_runs_as_shown() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join(".cache");
    let env = [("SDFMARCH_CACHE_DIR", cache.as_os_str())];
    let commands: Vec<DocCommand> = doc_commands(root)
        .into_iter()
        .filter(|c| c.place.starts_with("README.md") && c.args[0] == "profile")
        .collect();
    assert!(!commands.is_empty(), "README.md shows no profile command");
    for c in commands {
        let argv: Vec<&str> = c.args.iter().map(String::as_str).collect();
        let o = common::run_sdfmarch(dir.path(), &argv, &env);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}: sdfmarch {}:\n{}",
            c.place,
            c.args.join(" "),
            text(&o)
        );
    }
}

/// README.md is a tour, not a copy of docs/: at most 300 lines (issue 18), one H1.
#[test]
fn the_readme_stays_within_its_size() {
    let readme = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("README.md"))
        .expect("README.md");
    let lines = readme.lines().count();
    assert!(lines <= 300, "README.md has {lines} lines, at most 300");
    let h1 = readme.lines().filter(|l| l.starts_with("# ")).count();
    assert_eq!(h1, 1, "README.md has {h1} top-level headings");
}
