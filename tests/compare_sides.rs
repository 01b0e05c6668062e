//! `sdfmarch compare` beyond live sides: saved frames (`render --frame`, `file:` sides) and their
//! refusal when they do not fit, the referee and its ranking, chosen pairs and per-pair
//! thresholds, "no thresholds given", the same-driver warning, unique labels and `--explain`.
//! Vulkan sides run on the system lavapipe under the validation layer.

use std::path::Path;
use std::process::Output;

use sdfmarch::frame::codec;

mod common;
use common::output_text as text;

const LVP_ICD: &str = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";

fn sdfmarch(dir: &Path, args: &[&str]) -> Output {
    common::run_sdfmarch(dir, args, &[("SDFMARCH_VALIDATION", "1".as_ref())])
}

fn json(dir: &Path, file: &str) -> serde_json::Value {
    let path = dir.join(file);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn saved_frames_round_trip_and_compare_with_live_sides() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (args, frame) in [
        (vec!["--size", "48x32", "--no-cache"], "vk.frame"),
        (
            vec!["--size", "48x32", "--backend", "cpu", "--precision", "f64"],
            "cpu.frame",
        ),
    ] {
        let mut a = vec!["render", "-o", "x.png", "--frame", frame];
        a.extend(args);
        let o = sdfmarch(d, &a);
        assert_eq!(o.status.code(), Some(0), "{}", text(&o));
        assert!(
            text(&o).contains(&format!("wrote the frame to {frame}")),
            "{}",
            text(&o)
        );
    }
    let (f, meta) = codec::read_frame_file_with_meta(&d.join("vk.frame")).unwrap();
    let meta = meta.expect("render --frame writes the metadata");
    assert_eq!((f.width, f.height), (48, 32));
    assert_eq!(meta.backend, "vulkan");
    assert_eq!(meta.scene, "built-in seed scene");
    assert_eq!(
        meta.scene_hash,
        format!("{:016x}", sdfmarch::scene::Scene::seed().content_hash())
    );
    assert!(
        meta.device.contains("llvmpipe") && meta.driver_info.contains("Mesa"),
        "{meta:?}"
    );
    assert_eq!(
        (meta.kernel.as_str(), meta.workgroup),
        ("specialised", [8, 8])
    );
    // The saved frames are bit for bit what the live sides render: exact at tolerance 0. The
    // size comes from the frames.
    let o = sdfmarch(
        d,
        &[
            "compare",
            "--side",
            "file:vk.frame",
            "--side",
            "vulkan",
            "--side",
            "file:cpu.frame",
            "--side",
            "cpu:f64",
            "--pairs",
            "1-2,3-4",
            "--tolerance",
            "0",
            "--max-rmse",
            "0",
            "--max-flips",
            "0",
            "-o",
            "out",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("side 1 'file:vk.frame' is a saved frame of built-in seed scene")
            && t.contains("PASS"),
        "{t}"
    );
    let j = json(d, "out/compare.json");
    assert_eq!(j["settings"]["width"], 48);
    assert_eq!(j["pairs"].as_array().unwrap().len(), 2);
    for p in j["pairs"].as_array().unwrap() {
        assert_eq!(p["stats"]["identical"], 48 * 32, "{p}");
    }
    // The frame file records what identifies its device and driver (not the vendor ids).
    let (saved, live) = (&j["sides"][0]["device"], &j["sides"][1]["device"]);
    for k in [
        "name",
        "device_type",
        "driver_name",
        "driver_info",
        "driver_version",
    ] {
        assert_eq!(saved[k], live[k], "{k}");
    }
    assert_eq!(saved["device_uuid"], live["device_uuid"]);
    assert!(
        live["vendor_id"].as_str().unwrap().starts_with("0x"),
        "{live}"
    );
    // The frame and its live side are the same driver: said so.
    assert!(
        t.contains("warning: sides 1 'file:vk.frame' and 2 'vulkan' are the same driver"),
        "{t}"
    );
}

#[test]
fn a_frame_that_does_not_fit_is_refused_naming_what_differs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = sdfmarch(
        d,
        &[
            "render", "--size", "40x30", "-o", "x.png", "--frame", "s.frame",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // A frame without metadata (format 1, or written by the library without it).
    let (f, _) = codec::read_frame_file_with_meta(&d.join("s.frame")).unwrap();
    codec::write_frame_file(&f, &d.join("bare.frame")).unwrap();
    std::fs::write(d.join("not.frame"), b"PNG...").unwrap();
    let warps = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/warps.ron");
    let warps = warps.to_str().unwrap();
    for (extra, says) in [
        (
            vec!["--size", "41x30"],
            "size: the frame is 40x30, this comparison renders 41x30",
        ),
        (
            vec![warps],
            "scene: the frame is of 'built-in seed scene' (hash",
        ),
        (
            vec!["--precision", "f64"],
            "precision: the frame was rendered with f32",
        ),
        (
            vec!["--kernel", "all-features"],
            "kernel: the frame was rendered with specialised",
        ),
    ] {
        let mut a = vec![
            "compare",
            "--side",
            "file:s.frame",
            "--side",
            "cpu",
            "-o",
            "o",
        ];
        a.extend(&extra);
        let o = sdfmarch(d, &a);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {t}");
        assert!(
            t.contains("side 1 'file:s.frame'")
                && t.contains("does not fit this comparison")
                && t.contains(says),
            "{extra:?}: {t}"
        );
    }
    for (side, says) in [
        ("file:bare.frame", "has no metadata"),
        ("file:not.frame", "not an sdfmarch frame"),
        ("file:missing.frame", "missing.frame"),
    ] {
        let o = sdfmarch(d, &["compare", "--side", side, "--side", "cpu", "-o", "o"]);
        assert_eq!(o.status.code(), Some(2), "{side}: {}", text(&o));
        assert!(text(&o).contains(says), "{side}: {}", text(&o));
    }
}

#[test]
fn a_referee_ranks_the_sides_and_thresholds_apply_per_pair() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "compare", "--size", "41x29", "--side", "cpu:f32", "--side", "vulkan",
    ];
    let run = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        sdfmarch(d, &a)
    };
    // --reference as a spec adds the side; every other side is compared with it only.
    let o = run(&["--reference", "cpu:f64", "-o", "r"]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("ranking by distance to the referee, side 3 'cpu:f64'")
            && t.contains("NO THRESHOLDS GIVEN: 2 pairs compared"),
        "{t}"
    );
    let j = json(d, "r/compare.json");
    let pairs: Vec<(u64, u64)> = j["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| (p["a"].as_u64().unwrap(), p["b"].as_u64().unwrap()))
        .collect();
    assert_eq!(pairs, [(3, 1), (3, 2)]);
    assert_eq!(j["ranking"].as_array().unwrap().len(), 2);
    assert_eq!(j["checked"], false);
    // A referee by number; a threshold on one pair fails that pair only.
    let o = run(&[
        "--side",
        "cpu:f64",
        "--reference",
        "3",
        "--max-rmse",
        "3-1=0",
        "-o",
        "t",
    ]);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    let j = json(d, "t/compare.json");
    assert_eq!(j["pairs"][0]["pass"], false, "{t}");
    assert_eq!(j["pairs"][1]["pass"], true, "{t}");
    assert!(
        t.contains("FAIL: RMSE") && t.contains("1 of 2 pairs fail"),
        "{t}"
    );
    // --max-flips, on every pair.
    let o = run(&[
        "--pairs",
        "1-2",
        "--max-flips",
        "0",
        "--max-interior-pixels",
        "0",
        "-o",
        "f",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    // A threshold on a pair that is not compared, a referee that is not a side, bad pairs.
    for (extra, says) in [
        (
            vec!["--pairs", "1-2", "--max-rmse", "2-1=1,"],
            "not a number",
        ),
        (vec!["--max-flips", "1-3=0"], "1-3, which is not compared"),
        (vec!["--reference", "nope"], "--reference 'nope'"),
        (vec!["--pairs", "1-1"], "with itself"),
        (
            vec!["--pairs", "1-2", "--reference", "1"],
            "cannot be used with",
        ),
    ] {
        let mut e = extra.clone();
        e.extend(["-o", "e"]);
        let o = run(&e);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(says), "{extra:?}: {}", text(&o));
    }
}

/// `--reference oracle`: the CPU reference in both precisions and lavapipe judged by the
/// independent oracle, its excused pixels listed and not counted; `--max-flips` holds its
/// wrong pixels; the oracle cannot run in a child.
#[test]
fn the_oracle_as_referee_judges_every_side() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = sdfmarch(
        d,
        &[
            "compare",
            "--size",
            "48x36",
            "--side",
            "cpu:f64",
            "--side",
            "cpu:f32",
            "--side",
            "vulkan",
            "--reference",
            "oracle",
            "--max-flips",
            "0",
            "-o",
            "o",
        ],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("ranking by distance to the referee, side 4 'oracle' (wrong pixels")
            && t.contains("judged by the oracle:")
            && t.contains("excused, not compared"),
        "{t}"
    );
    let j = json(d, "o/compare.json");
    assert_eq!(j["sides"][3]["backend"], "oracle");
    for p in j["pairs"].as_array().unwrap() {
        let v = &p["oracle"];
        assert_eq!(p["a"], 4, "{p}");
        assert_eq!(v["side"], p["b"], "{p}");
        let wrong = ["phantom", "overshoot", "missed", "material", "non_finite"]
            .iter()
            .map(|k| v[k].as_u64().unwrap())
            .sum::<u64>();
        assert_eq!(wrong, 0, "{v}");
        let parts = [
            "agree",
            "near_miss",
            "material_edge",
            "out_of_steps",
            "far_plane",
            "colour_differ",
        ]
        .iter()
        .map(|k| v[k].as_u64().unwrap())
        .sum::<u64>();
        assert_eq!(parts, 48 * 36, "every pixel is counted once: {v}");
    }
    let ranked: Vec<&str> = j["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["label"].as_str().unwrap())
        .collect();
    assert_eq!(ranked.len(), 3, "{t}");
    assert!(j["ranking"][0]["excused"].is_u64(), "{}", j["ranking"]);
    let o = sdfmarch(
        d,
        &[
            "compare",
            "--size",
            "8x6",
            "--side",
            "cpu",
            "--side",
            "env:A=1:oracle",
            "-o",
            "e",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("the oracle renders on the CPU in this process"),
        "{}",
        text(&o)
    );
}

#[test]
fn two_sides_on_one_driver_are_warned_of_and_labels_stay_unique() {
    assert!(
        Path::new(LVP_ICD).is_file(),
        "{LVP_ICD} is missing: install mesa-vulkan-drivers"
    );
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for sub in ["a", "b"] {
        std::fs::create_dir(d.join(sub)).unwrap();
        std::fs::copy(LVP_ICD, d.join(sub).join("lvp_icd.json")).unwrap();
    }
    let o = sdfmarch(
        d,
        &[
            "compare",
            "--size",
            "24x16",
            "--side",
            "icd:a/lvp_icd.json",
            "--side",
            "icd:b/lvp_icd.json",
            "--side",
            "vulkan",
            "--max-rmse",
            "0",
            "-o",
            "o",
        ],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("'icd:a/lvp_icd.json'") && t.contains("'icd:b/lvp_icd.json'"),
        "labels made unique: {t}"
    );
    assert_eq!(t.matches("are the same driver").count(), 3, "{t}");
    assert!(t.contains("device UUID"), "{t}");
    // Two copies of one manifest differ in the manifest only: said so, not "none against none".
    assert!(!t.contains("none against none"), "{t}");
    assert!(t.contains("only their driver manifests differ"), "{t}");
    let sheet = image::open(d.join("o/contact-sheet.png")).unwrap();
    assert!(sheet.width() > 3 * 24);
}

#[test]
fn explain_renders_the_differing_pairs_again_with_software_builtins() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // At tolerance 0 lavapipe and the CPU differ in their last bits: something to explain.
    let o = sdfmarch(
        d,
        &[
            "compare",
            "--size",
            "40x30",
            "--side",
            "cpu:f32",
            "--side",
            "vulkan",
            "--tolerance",
            "0",
            "--explain",
            "-o",
            "x",
        ],
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let j = json(d, "x/compare.json");
    let e = &j["explanations"][0];
    let swaps: Vec<&str> = e["swaps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["swap"].as_str().unwrap())
        .collect();
    assert_eq!(swaps, ["sin/cos", "pow", "sin/cos + pow"], "{e}");
    assert_eq!(
        e["rerendered"],
        serde_json::json!([2]),
        "only the Vulkan side renders again"
    );
    assert!(e["interior_differ"].as_u64().unwrap() > 0, "{e}");
    let builtins = j["sides"][1]["builtins"].as_array().unwrap();
    assert_eq!(
        builtins.len(),
        3,
        "the Vulkan side's probe of sin, cos, pow"
    );
    assert!(
        t.contains("explain: the differing pairs rendered again") && t.contains("=> "),
        "{t}"
    );
    // A scene without trigonometry or specular has nothing to swap, and says so.
    let scene = d.join("plain.ron");
    let matte = sdfmarch::scene::Material::new([0.8, 0.8, 0.8], 8.0, 0.0);
    let mut plain =
        sdfmarch::scene::Scene::new(sdfmarch::scene::builder::sphere(1.0).material(matte));
    plain.settings.ao = None;
    assert!(
        !sdfmarch::render::builtin_uses(&plain).any(),
        "no sin, cos or pow to swap"
    );
    std::fs::write(&scene, plain.to_ron()).unwrap();
    let o = sdfmarch(
        d,
        &[
            "compare",
            scene.to_str().unwrap(),
            "--size",
            "24x16",
            "--side",
            "cpu:f32",
            "--side",
            "vulkan",
            "--tolerance",
            "0",
            "--explain",
            "-o",
            "y",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let j = json(d, "y/compare.json");
    for e in j["explanations"].as_array().unwrap() {
        assert!(e["swaps"].as_array().unwrap().is_empty(), "{e}");
        assert!(
            e["summary"]
                .as_str()
                .unwrap()
                .contains("no builtin to swap"),
            "{e}"
        );
    }
}
