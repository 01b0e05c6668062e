//! Every command's JSON output against its schema in docs/schema/ (docs/schema/README.md): each
//! command runs at a small size on the default Vulkan device (lavapipe in CI) under the
//! validation layer, and what it writes must validate, carry its own schema's name, and follow
//! the rules across reports that a schema cannot express: no `_ms`/`_ns` field anywhere, no
//! `F32`/`F64` spelling.

use std::path::Path;

use serde_json::Value;

mod common;
use common::output_text as text;

fn schema(name: &str) -> jsonschema::Validator {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("docs/schema")
        .join(format!("{name}.schema.json"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    let schema: Value = serde_json::from_str(&text).unwrap_or_else(|e| panic!("{path:?}: {e}"));
    jsonschema::validator_for(&schema).unwrap_or_else(|e| panic!("{path:?} is no schema: {e}"))
}

/// Runs `sdfmarch args` in `dir` (validation on, caches in `dir`); it must succeed.
fn run(dir: &Path, args: &[&str]) -> String {
    let cache = dir.join(".cache");
    let o = common::run_sdfmarch(
        dir,
        args,
        &[
            ("SDFMARCH_VALIDATION", "1".as_ref()),
            ("SDFMARCH_CACHE_DIR", cache.as_os_str()),
        ],
    );
    assert!(o.status.success(), "sdfmarch {args:?}: {}", text(&o));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Every key path in `v` that breaks a rule across reports.
fn rule_breaks(v: &Value, path: &str, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let unit = k.ends_with("_ms") || k.ends_with("_ns") || k.ends_with("_us");
                let unit = unit || k.contains("_ms_") || k.contains("_ns_");
                if unit {
                    out.push(format!("{path}.{k}: not in seconds"));
                }
                rule_breaks(x, &format!("{path}.{k}"), out);
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                rule_breaks(x, &format!("{path}[{i}]"), out);
            }
        }
        Value::String(s) if s == "F32" || s == "F64" => {
            out.push(format!("{path}: {s:?}, not the command line's spelling"));
        }
        _ => {}
    }
}

/// Validates `json` (the output of `what`) against schema `name`.
fn check(name: &str, what: &str, json: &str) -> Value {
    let v: Value =
        serde_json::from_str(json).unwrap_or_else(|e| panic!("{what}: not JSON ({e}):\n{json}"));
    let errors: Vec<String> = schema(name)
        .iter_errors(&v)
        .map(|e| format!("  at {}: {e}", e.instance_path()))
        .collect();
    assert!(
        errors.is_empty(),
        "{what} does not follow docs/schema/{name}.schema.json:\n{}",
        errors.join("\n")
    );
    assert_eq!(v["schema"]["name"], format!("sdfmarch-{name}"), "{what}");
    assert_eq!(v["tool_version"], env!("CARGO_PKG_VERSION"), "{what}");
    let mut breaks = Vec::new();
    rule_breaks(&v, "", &mut breaks);
    assert!(breaks.is_empty(), "{what}:\n{}", breaks.join("\n"));
    v
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"))
}

#[test]
fn render_json_to_stdout_and_to_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let out = run(
        d,
        &["render", "--size", "32x24", "--json", "-", "-o", "r.png"],
    );
    let v = check("render", "render --json -", &out);
    assert_eq!(v["backend"], "vulkan");
    assert_eq!(
        v["hit_pixels"].as_u64().unwrap()
            + v["missed_pixels"].as_u64().unwrap()
            + v["out_of_steps_pixels"].as_u64().unwrap(),
        32 * 24
    );
    assert!(v["render_s"].as_f64().unwrap() <= v["wall_s"].as_f64().unwrap());
    run(
        d,
        &[
            "render",
            "--backend",
            "cpu",
            "--size",
            "16x12",
            "--precision",
            "f64",
            "--json",
            "c.json",
        ],
    );
    let v = check(
        "render",
        "render --backend cpu --json FILE",
        &read(d, "c.json"),
    );
    assert_eq!(
        (v["precision"].as_str(), v["device"].is_null()),
        (Some("f64"), true)
    );
}

#[test]
fn devices_json() {
    let dir = tempfile::tempdir().unwrap();
    let v = check(
        "devices",
        "devices --json",
        &run(dir.path(), &["devices", "--json"]),
    );
    assert!(!v["devices"].as_array().unwrap().is_empty());
}

#[test]
fn compare_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    run(
        d,
        &[
            "compare", "--size", "16x12", "--side", "vulkan", "--side", "cpu:f32", "-o", "cmp",
        ],
    );
    check("compare", "compare", &read(d, "cmp/compare.json"));
}

#[test]
fn profile_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "profile",
        "--size",
        "16x12",
        "--workgroups",
        "8x8",
        "--tiles",
        "8x8",
        "--repeats",
        "1",
        "-o",
        "p",
    ];
    run(d, &args);
    check("profile", "profile", &read(d, "p.json"));
}

#[test]
fn tradeoff_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "tradeoff",
        "--size",
        "16x12",
        "--steps",
        "16,32",
        "--epsilon",
        "1e-3",
        "--repeats",
        "1",
        "-o",
        "t",
    ];
    run(d, &args);
    check("tradeoff", "tradeoff", &read(d, "t.json"));
}

#[test]
fn stability_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    run(
        d,
        &[
            "stability",
            "--case",
            "stiff/twist_l20",
            "--size",
            "16x12",
            "--json",
            "s.json",
        ],
    );
    check("stability", "stability", &read(d, "s.json"));
}

#[test]
fn bench_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let args = [
        "bench",
        "--size",
        "16x12",
        "--scaled-size",
        "8x8",
        "--primitives",
        "1",
        "--repeats",
        "1",
        "--no-cpu",
        "--json",
        "b.json",
    ];
    run(d, &args);
    check("bench", "bench", &read(d, "b.json"));
}

#[test]
fn probe_json() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    run(d, &["probe", "--json", "p.json"]);
    check("probe", "probe", &read(d, "p.json"));
}
