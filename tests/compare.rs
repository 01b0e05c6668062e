//! `sdfmarch compare`: sides compared with themselves are exact, lavapipe stays within the GPU
//! tests' bounds of the CPU reference, a perturbed frame is caught and located, bad sides are
//! named, `env:`/`icd:` sides really render in a child with their environment, and the exit
//! status follows the thresholds.
//!
//! The Vulkan sides run on lavapipe with validation on and must tear down cleanly; without a
//! Vulkan driver these tests fail with the install hint, they never skip.

use std::path::Path;
use std::process::Output;

use sdfmarch::Precision;
use sdfmarch::frame::diff::Region;
use sdfmarch::frame::{NO_MATERIAL, Outcome};
use sdfmarch::report::compare::{
    self, CompareReport, CompareSettings, DEFAULT_TOLERANCE, PairChoice, Side, SideRender,
    Thresholds,
};
use sdfmarch::scene::Scene;

mod common;
use common::output_text as text;

const LVP_ICD: &str = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";

fn settings(width: u32, height: u32) -> CompareSettings {
    CompareSettings {
        width,
        height,
        validation: true,
        executable: Some(env!("CARGO_BIN_EXE_sdfmarch").into()),
        ..CompareSettings::default()
    }
}

fn sides(specs: &[&str]) -> Vec<Side> {
    specs
        .iter()
        .map(|s| s.parse().unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn run(
    scene: &Scene,
    specs: &[&str],
    s: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
) -> (CompareReport, Vec<SideRender>) {
    compare::compare(
        "test scene",
        scene,
        &sides(specs),
        s,
        tolerance,
        thresholds,
        &PairChoice::All,
        &mut |_, _| {},
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

/// Every Vulkan side: validation silent, every object freed.
fn assert_clean(report: &CompareReport) {
    for i in &report.sides {
        if i.backend == "vulkan" {
            let v = i.validation.as_ref().expect("validation was on");
            assert!(v.problems.is_empty(), "side {}: {:?}", i.index, v.problems);
            assert_eq!(i.teardown_clean, Some(true), "side {} leaked", i.index);
        }
    }
}

fn assert_exact(report: &CompareReport, a: usize, b: usize) {
    let p = report.pairs.iter().find(|p| (p.a, p.b) == (a, b)).unwrap();
    let d = &p.stats;
    assert!(
        d.identical == d.pixels()
            && d.max_abs == 0.0
            && d.rmse == 0.0
            && d.psnr.is_infinite()
            && d.flips == 0
            && d.interior_differ == 0
            && d.max_depth_ulps == 0
            && d.step_differ == 0
            && d.region.is_none()
            && d.worst.is_none(),
        "{a} vs {b} is not exact: {}",
        d.summary()
    );
    assert!(p.pass, "{:?}", p.failures);
}

#[test]
fn a_side_compared_with_itself_is_exact() {
    let scene = Scene::seed();
    let exact = Thresholds {
        max_rmse: Some(0.0),
        max_interior_pixels: Some(0),
        ..Thresholds::default()
    };
    let (report, renders) = run(
        &scene,
        &[
            "vulkan", "vulkan", "cpu:f32", "cpu:f32", "cpu:f64", "cpu:f64",
        ],
        &settings(97, 61),
        0.0,
        exact,
    );
    assert_exact(&report, 1, 2);
    assert_exact(&report, 3, 4);
    assert_exact(&report, 5, 6);
    assert_eq!(renders[0].frame, renders[1].frame);
    // Not trivially exact: the frames hold a picture, and different sides do differ.
    let [hit, far, ..] = renders[0].frame.outcome_counts();
    assert!(hit > 1000 && far > 500, "{hit} hits, {far} misses");
    let f32_f64 = report.pairs.iter().find(|p| (p.a, p.b) == (3, 5)).unwrap();
    assert!(f32_f64.stats.rmse > 0.0 && !f32_f64.pass);
    assert!(!report.pass);
    assert_clean(&report);
}

#[test]
fn a_driver_by_its_icd_manifest_renders_in_a_child_what_the_device_renders_here() {
    assert!(
        Path::new(LVP_ICD).is_file(),
        "{LVP_ICD} is missing: install lavapipe (apt-get install mesa-vulkan-drivers)"
    );
    let scene = Scene::seed();
    let icd = format!("icd:{LVP_ICD}");
    let (report, renders) = run(
        &scene,
        &["vulkan:llvmpipe", &icd],
        &settings(97, 61),
        0.0,
        Thresholds::default(),
    );
    assert_exact(&report, 1, 2);
    let (here, child) = (&report.sides[0], &report.sides[1]);
    assert_eq!(here.child_pid, None);
    let pid = child.child_pid.expect("the icd side ran in a child");
    assert_ne!(pid, std::process::id());
    assert_eq!(
        child.env,
        [
            ("VK_DRIVER_FILES".to_string(), LVP_ICD.to_string()),
            ("VK_ICD_FILENAMES".to_string(), LVP_ICD.to_string())
        ]
    );
    assert_eq!(child.label, "icd:lvp_icd.x86_64.json");
    // The report states each side's device, driver and version.
    for i in [&here.device, &child.device] {
        assert!(i.name.contains("llvmpipe"), "{}", i.name);
        assert_eq!(i.driver_name, "llvmpipe");
        assert!(i.driver_info.contains("Mesa"), "{}", i.driver_info);
        assert!(!i.driver_version.is_empty() && i.api_version.starts_with("1."));
        assert!(
            i.vendor_id.starts_with("0x") && i.driver_id == "MESA_LLVMPIPE",
            "{i:?}"
        );
    }
    assert_eq!(
        here.device, child.device,
        "one device, whichever process saw it"
    );
    assert_eq!(renders[1].frame.len(), 97 * 61);
    assert_clean(&report);
}

#[test]
fn lavapipe_against_cpu_f32_stays_within_the_gpu_tests_tolerance() {
    // tests/gpu_vs_cpu.rs, bounds F32: interior 2e-4, ≤ max(2, 0.05 %) flips, all at an edge.
    let mut worst = 0.0f32;
    for (name, scene) in common::example_scenes() {
        let (report, renders) = run(
            &scene,
            &["vulkan", "cpu:f32"],
            &settings(97, 61),
            DEFAULT_TOLERANCE,
            Thresholds {
                max_rmse: None,
                max_interior_pixels: Some(0),
                ..Thresholds::default()
            },
        );
        let d = &report.pairs[0].stats;
        let allowed_flips = 2usize.max(d.pixels() / 2000);
        if !(report.pass && d.flips <= allowed_flips && d.flips_off_edge == 0) {
            let files = common::write_failure_images(
                &format!("compare-{name}"),
                &renders[1].frame,
                &renders[0].frame,
                scene.exposure as f32,
            );
            panic!(
                "{name}: lavapipe vs CPU f32 beyond the GPU tests' bounds: {}\nimages: {files}",
                d.summary()
            );
        }
        worst = worst.max(d.max_abs_interior);
        assert_clean(&report);
    }
    eprintln!("lavapipe vs CPU f32, worst interior difference {worst:.3e}");
}

/// The written heat map is `map` with its legend strip (ramp and range) below it.
fn assert_map_with_legend(written: &image::RgbImage, map: &image::RgbImage) {
    let (w, h) = map.dimensions();
    assert_eq!(
        &image::imageops::crop_imm(written, 0, 0, w, h).to_image(),
        map
    );
    assert_eq!(
        written.height(),
        h + sdfmarch::report::common::legend::STRIP
    );
}

#[test]
fn a_perturbed_frame_is_caught_and_located() {
    let scene = Scene::seed();
    let base = sdfmarch::cpu::render(&scene, 97, 61, Precision::F32, &|_| {});
    // A 3×2 block of the floor, brightened by 0.01 in red: interior pixels beyond 2e-4.
    let mut shifted = base.clone();
    for y in 50..52 {
        for x in 70..73 {
            let i = base.index(x, y);
            assert!(base.is_hit(i), "({x}, {y}) is not on a surface");
            shifted.color[i][0] += 0.01;
        }
    }
    // One pixel that hit now misses: a silhouette flip.
    let mut flipped = base.clone();
    let i = base.index(20, 52);
    assert!(base.is_hit(i));
    flipped.outcome[i] = Outcome::Far;
    flipped.material[i] = NO_MATERIAL;
    let renders = vec![
        SideRender::from_frame(1, "reference", base),
        SideRender::from_frame(2, "shifted", shifted),
        SideRender::from_frame(3, "flipped", flipped),
    ];
    let thresholds = Thresholds {
        max_rmse: None,
        max_interior_pixels: Some(0),
        ..Thresholds::default()
    };
    let s = CompareSettings {
        width: 97,
        height: 61,
        ..CompareSettings::default()
    };
    let mut report = compare::build_report(
        "seed",
        &scene,
        &s,
        DEFAULT_TOLERANCE,
        thresholds,
        &PairChoice::All,
        &renders,
    )
    .unwrap();

    let shift = &report.pairs[0];
    let d = &shift.stats;
    assert_eq!((d.interior_differ, d.flips), (6, 0), "{}", d.summary());
    assert_eq!(
        d.region,
        Some(Region {
            x: 70,
            y: 50,
            width: 3,
            height: 2
        })
    );
    let w = d.worst.unwrap();
    assert!((70..73).contains(&w.x) && (50..52).contains(&w.y), "{w:?}");
    assert!((w.b[0] - w.a[0] - 0.01).abs() < 1e-6 && (w.abs - 0.01).abs() < 1e-6);
    assert!(!shift.pass && shift.failures[0].contains("6 interior pixels"));
    // The heat map lights exactly the block.
    let map = compare::heat_map(shift, &renders).unwrap();
    for (x, y, p) in map.enumerate_pixels() {
        let inside = (70..73).contains(&x) && (50..52).contains(&y);
        assert_eq!(
            p.0 != [0, 0, 0],
            inside,
            "heat map at ({x}, {y}): {:?}",
            p.0
        );
    }

    let flip = &report.pairs[1];
    let d = &flip.stats;
    assert_eq!((d.interior_differ, d.flips), (0, 1), "{}", d.summary());
    assert_eq!(
        d.region,
        Some(Region {
            x: 20,
            y: 52,
            width: 1,
            height: 1
        })
    );
    assert!(flip.pass, "flips are counted, not thresholded");
    let map = compare::heat_map(flip, &renders).unwrap();
    assert_eq!(map.get_pixel(20, 52).0, [255, 0, 255]);
    assert_eq!(map.pixels().filter(|p| p.0 != [0, 0, 0]).count(), 1);

    // Written out: the heat maps, the contact sheet and the JSON say the same.
    let dir = tempfile::tempdir().unwrap();
    compare::write_outputs(&mut report, &renders, 1.6, dir.path(), None).unwrap();
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("compare.json")).unwrap())
            .unwrap();
    let pair = &json["pairs"][0];
    assert_eq!(pair["stats"]["interior_differ"], 6);
    assert_eq!(pair["stats"]["region"]["x"], 70);
    assert_eq!(pair["stats"]["region"]["width"], 3);
    assert_eq!(
        pair["stats"]["worst"]["y"].as_u64().map(|y| y >= 50),
        Some(true)
    );
    assert_eq!(pair["pass"], false);
    assert_eq!(json["pass"], false);
    let written = image::open(dir.path().join("diff-1-2.png"))
        .unwrap()
        .to_rgb8();
    assert_map_with_legend(
        &written,
        &compare::heat_map(&report.pairs[0], &renders).unwrap(),
    );
    let sheet = image::open(dir.path().join("contact-sheet.png")).unwrap();
    assert!(sheet.width() > 3 * 97 && sheet.height() > 2 * 61);
    let table = compare::table(&report);
    assert!(
        table.contains("differences within 3x2 at (70, 50)"),
        "{table}"
    );
}

#[test]
fn a_missing_icd_or_a_side_that_fails_to_render_is_named() {
    let scene = Scene::seed();
    let s = settings(41, 29);
    let err = |specs: &[&str]| {
        compare::compare(
            "seed",
            &scene,
            &sides(specs),
            &s,
            DEFAULT_TOLERANCE,
            Thresholds::default(),
            &PairChoice::All,
            &mut |_, _| {},
        )
        .expect_err("the comparison fails")
        .to_string()
    };

    let e = err(&["cpu:f32", "gone=icd:/no/such/driver_icd.json"]);
    assert!(
        e.starts_with("side 2 'gone' (icd:/no/such/driver_icd.json)")
            && e.contains("ICD manifest /no/such/driver_icd.json cannot be read"),
        "{e}"
    );

    let e = err(&["cpu:f32", "vulkan:no-such-gpu"]);
    assert!(
        e.starts_with("side 2 'vulkan:no-such-gpu'") && e.contains("no Vulkan device matches"),
        "{e}"
    );

    // A manifest that exists but names a driver library that does not: the child fails.
    let dir = tempfile::tempdir().unwrap();
    let manifest = dir.path().join("broken_icd.json");
    std::fs::write(
        &manifest,
        r#"{"file_format_version": "1.0.0",
            "ICD": {"library_path": "/no/such/libvulkan_broken.so", "api_version": "1.3.0"}}"#,
    )
    .unwrap();
    let spec = format!("icd:{}", manifest.display());
    let e = err(&["vulkan", &spec, "cpu:f32"]);
    assert!(
        e.starts_with("side 2 'icd:broken_icd.json'")
            && e.contains("the child process failed")
            && e.contains("Vulkan"),
        "{e}"
    );

    // A child side whose render fails reports the child's own error.
    let e = err(&["cpu:f32", "env:SDFMARCH_TEST=1:vulkan:no-such-gpu"]);
    assert!(
        e.starts_with("side 2 'env:SDFMARCH_TEST=1:vulkan:no-such-gpu'")
            && e.contains("the child process failed")
            && e.contains("no Vulkan device matches"),
        "{e}"
    );
}

#[test]
fn an_env_side_renders_in_a_child_that_has_the_variables() {
    let scene = Scene::seed();
    let (report, renders) = run(
        &scene,
        &[
            "cpu:f32",
            "one=env:RAYON_NUM_THREADS=1,SDFMARCH_TEST=x:cpu:f32",
            "vulkan",
            "lvp128=env:LP_NATIVE_VECTOR_WIDTH=128:vulkan",
        ],
        &settings(97, 61),
        DEFAULT_TOLERANCE,
        Thresholds {
            max_rmse: None,
            max_interior_pixels: Some(0),
            ..Thresholds::default()
        },
    );
    let cpu_child = &report.sides[1];
    let pid = cpu_child.child_pid.expect("the env side ran in a child");
    assert_ne!(pid, std::process::id());
    assert!(
        cpu_child.device.name.ends_with("(1 rayon thread)"),
        "the child did not run with RAYON_NUM_THREADS=1: {}",
        cpu_child.device.name
    );
    assert_eq!(cpu_child.env.len(), 2);
    // The CPU reference does not depend on its thread count.
    assert_exact(&report, 1, 2);

    // LP_NATIVE_VECTOR_WIDTH=128: lavapipe compiles for 128-bit vectors (4 lanes a subgroup).
    let (wide, narrow) = (&report.sides[2], &report.sides[3]);
    assert!(
        wide.device.name.contains("256 bits"),
        "{}",
        wide.device.name
    );
    assert!(
        narrow.device.name.contains("128 bits"),
        "{}",
        narrow.device.name
    );
    assert!(narrow.child_pid.is_some() && wide.child_pid.is_none());
    assert_eq!(
        (wide.device.subgroup_size, narrow.device.subgroup_size),
        (8, 4)
    );
    let vs = |a, b| {
        &report
            .pairs
            .iter()
            .find(|p| (p.a, p.b) == (a, b))
            .unwrap()
            .stats
    };
    // Both widths stay within the GPU tests' bounds of the CPU reference.
    for (a, b) in [(1, 3), (1, 4)] {
        let d = vs(a, b);
        assert!(
            d.interior_differ == 0 && d.flips_off_edge == 0 && d.flips <= 2,
            "{a} vs {b}: {}",
            d.summary()
        );
    }
    eprintln!(
        "lavapipe 256 vs 128 bits: {}\n  GPU time {:?} s vs {:?} s",
        vs(3, 4).summary(),
        wide.gpu_s,
        narrow.gpu_s
    );
    assert_eq!(renders[3].frame.len(), 97 * 61);
    assert_clean(&report);
}

fn sdfmarch(dir: &Path, args: &[&str]) -> Output {
    // As in tests/cli.rs: every Vulkan side under the validation layer.
    common::run_sdfmarch(dir, args, &[("SDFMARCH_VALIDATION", "1".as_ref())])
}

#[test]
fn the_command_writes_its_outputs_and_exits_by_the_thresholds() {
    let dir = tempfile::tempdir().unwrap();
    let cpu = [
        "compare", "--size", "41x29", "--side", "cpu:f32", "--side", "cpu:f64",
    ];
    let with = |extra: &[&str]| {
        let mut a = cpu.to_vec();
        a.extend_from_slice(extra);
        sdfmarch(dir.path(), &a)
    };

    let o = with(&["-o", "out"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("sdfmarch CPU reference")
            && out.contains("1-2")
            && out.contains("NO THRESHOLDS GIVEN: 1 pair compared, nothing checked")
            && !out.contains("PASS"),
        "{out}"
    );
    let json: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("out/compare.json")).unwrap(),
    )
    .unwrap();
    let rmse = json["pairs"][0]["stats"]["rmse"].as_f64().unwrap();
    assert!(rmse > 0.0, "f32 and f64 differ somewhere");
    assert_eq!(json["sides"][1]["precision"], "f64");
    assert_eq!(json["settings"]["width"], 41);
    for f in ["out/diff-1-2.png", "out/contact-sheet.png"] {
        assert!(image::open(dir.path().join(f)).is_ok(), "{f}");
    }

    // Thresholds: the pair's RMSE passes a bound above it and fails one below it.
    let above = format!("{}", rmse * 1.01);
    let below = format!("{}", rmse * 0.99);
    let o = with(&["-o", "t1", "--max-rmse", &above]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let o = with(&["-o", "t2", "--max-rmse", &below]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("FAIL: RMSE"), "{}", text(&o));
    let interior = json["pairs"][0]["stats"]["interior_differ"]
        .as_u64()
        .unwrap();
    let o = with(&["-o", "t3", "--tolerance", "0", "--max-interior-pixels", "0"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("--max-interior-pixels 0"), "{}", text(&o));
    let o = with(&["-o", "t4", "--max-interior-pixels", &interior.to_string()]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));

    // Lavapipe against the CPU reference, as a driver's CI would run it.
    let o = sdfmarch(
        dir.path(),
        &[
            "compare",
            "--size",
            "41x29",
            "--side",
            "vulkan",
            "--side",
            "cpu:f32",
            "--max-rmse",
            "1e-4",
            "--max-interior-pixels",
            "0",
            "-o",
            "ci",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(text(&o).contains("llvmpipe"), "{}", text(&o));
    // SDFMARCH_VALIDATION=1 turned the layer on without --validation; it stayed silent.
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("ci/compare.json")).unwrap())
            .unwrap();
    let vk = &json["sides"][0];
    assert_eq!(vk["backend"], "vulkan");
    assert!(vk["validation"]["messages"].as_u64().unwrap() > 0, "{vk}");
    assert_eq!(
        vk["validation"]["problems"].as_array().map(Vec::len),
        Some(0)
    );
    assert_eq!(vk["teardown_clean"], true);

    // Errors exit 2, naming the side.
    for (args, says) in [
        (vec!["compare", "--side", "cpu"], "at least two --side"),
        (
            vec!["compare", "--side", "cpu", "--side", "gpu"],
            "--side 'gpu': unknown side",
        ),
        (
            vec![
                "compare",
                "--size",
                "8x8",
                "--side",
                "cpu",
                "--side",
                "icd:/nope.json",
            ],
            "side 2 'icd:nope.json' (icd:/nope.json): the ICD manifest /nope.json cannot be read",
        ),
        (
            vec!["compare", "--side", "cpu", "--side", "cpu", "--max-rmse=-1"],
            "--max-rmse must be",
        ),
    ] {
        let o = sdfmarch(dir.path(), &args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(text(&o).contains(says), "{args:?}: {}", text(&o));
    }
}
