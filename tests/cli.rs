//! The command line: default render, outputs, info, and clear errors with a non-zero exit.

use std::path::Path;

mod common;
use common::output_text as text;
use common::run_validated as sdfmarch;

fn scene_path(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn render_with_no_arguments_writes_the_seed_at_1024x768() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["render", "--backend", "cpu"]);
    assert!(o.status.success(), "{}", text(&o));
    let img = image::open(dir.path().join("seed.png")).unwrap();
    assert_eq!((img.width(), img.height()), (1024, 768));
    let summary = text(&o);
    assert!(
        summary.contains("1024x768") && summary.contains("rays/s"),
        "{summary}"
    );
    // Not a blank picture: the floor, the column and the sky give many distinct colours.
    let rgb = img.to_rgb8();
    let mut colours: Vec<[u8; 3]> = rgb.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 1000,
        "only {} distinct colours",
        colours.len()
    );
}

#[test]
fn exr_output_is_linear_float_and_aovs_are_written() {
    let dir = tempfile::tempdir().unwrap();
    let seed = scene_path("seed.ron");
    let o = sdfmarch(
        dir.path(),
        &[
            "render",
            &seed,
            "--backend",
            "cpu",
            "--size",
            "27x51",
            "-o",
            "out.exr",
            "--aov",
            "depth,normal,steps,material,outcome",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let exr = image::open(dir.path().join("out.exr"))
        .unwrap()
        .to_rgba32f();
    assert_eq!((exr.width(), exr.height()), (27, 51));
    let frame = sdfmarch::cpu::render(
        &sdfmarch::scene::Scene::seed(),
        27,
        51,
        sdfmarch::Precision::F32,
        &|_| {},
    );
    for (i, p) in exr.pixels().enumerate() {
        assert_eq!(
            p.0, frame.color[i],
            "pixel {i}: the EXR holds the linear frame"
        );
    }
    // Each AOV heat map is the frame's size with its legend strip below (at least 160 px
    // wide for the labels): the ramp from its dark to its bright end, and the range.
    use sdfmarch::frame::output::{Aov, aov_image, heat};
    use sdfmarch::report::common::legend::{STRIP, ramp_ends};
    for (aov, name) in [
        (Aov::Depth, "depth"),
        (Aov::Normal, "normal"),
        (Aov::Steps, "steps"),
        (Aov::Material, "material"),
        (Aov::Outcome, "outcome"),
    ] {
        let img = image::open(dir.path().join(format!("out.{name}.png")))
            .unwrap()
            .to_rgb8();
        assert_eq!((img.width(), img.height()), (160, 51 + STRIP), "{name}");
        let map = image::imageops::crop_imm(&img, 0, 0, 27, 51).to_image();
        assert_eq!(
            map,
            aov_image(&frame, aov),
            "{name}: the map above the legend"
        );
        let (lo, hi) = ramp_ends(&img, 51).unwrap();
        if matches!(aov, Aov::Depth | Aov::Steps) {
            let want = (heat(0.0), heat(1.0));
            assert_eq!((lo.0, hi.0), want, "{name}: the legend's ramp");
        } else {
            assert_ne!(lo.0, heat(0.0), "{name}: a categorical map has no ramp");
        }
        if aov == Aov::Normal {
            // The bottom middle pixel sees the floor: normal (0, 1, 0), colour (128, 255, 128).
            assert_eq!(
                img.get_pixel(13, 50).0,
                [128, 255, 128],
                "the floor's normal"
            );
        }
    }
    // No temporary file is left behind.
    let names: Vec<String> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    assert!(names.iter().all(|n| !n.contains(".tmp")), "{names:?}");
}

#[test]
fn info_lists_features_bounds_and_warp_bounds() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["info", &scene_path("warps.ron")]);
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    for needle in [
        "features:",
        "Twist",
        "Bend",
        "Onion",
        "Displace",
        "bounds:",
        "Lipschitz bound",
        "twist: Lipschitz bound",
        "bend: Lipschitz bound",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in:\n{t}");
    }
}

/// Bad input of every kind, each with what its error must say ([`bad_input_gives_a_clear_error_and_non_zero_exit`]).
const BAD_INPUT: &[(&[&str], &str)] = &[
    (
        &["render", "broken.ron", "--backend", "cpu"],
        "broken.ron:4:",
    ),
    (
        &["render", "bad.ron", "--backend", "cpu"],
        "root.union[2].twist.rate: must be finite",
    ),
    (
        &["render", "missing.ron", "--backend", "cpu"],
        "cannot read scene file missing.ron",
    ),
    (
        &["render", "--size", "0x10", "--backend", "cpu"],
        "width and height must be at least 1",
    ),
    (
        &["render", "--size", "4294967296x1", "--backend", "cpu"],
        "'4294967296' is too large (at most 65536)",
    ),
    (&["render", "--shard", "1/0"], "N must be at least 1"),
    // A negative number is a flag's value, refused by the flag's check (clap said
    // "unexpected argument '-1' found", naming no flag).
    (
        &["tradeoff", "--epsilon", "-1", "--size", "8x6"],
        "--epsilon: -1: the hit epsilon must be finite",
    ),
    (
        &["compare", "--side", "cpu", "--max-flips", "-1"],
        "--max-flips '-1'",
    ),
    (&["render", "--shard", "3/2"], "must be in 1..=2"),
    (
        &["render", "--backend", "cpu", "--device", "0"],
        "--device only applies to --backend vulkan",
    ),
    (
        &[
            "render",
            "--backend",
            "cpu",
            "--shard",
            "1/2",
            "-o",
            "x.png",
        ],
        "a shard writes a partial frame file for `sdfmarch merge`, not an image: name it \
         .sdfpart (e.g. -o x.sdfpart)",
    ),
    (
        &[
            "render",
            "--backend",
            "cpu",
            "--shard",
            "1/2",
            "-o",
            "x.EXR",
        ],
        "not an image",
    ),
    (
        &["compare", "--side", "cpu", "--side", "cpu:f64", "-o", "-"],
        "--out -: compare writes a folder",
    ),
    (
        &["profile", "-o", "-"],
        "-o is the prefix of the files written",
    ),
    (
        &["tradeoff", "-o", "-"],
        "-o is the prefix of the files written",
    ),
    (
        &["render", "--size", "banana", "--backend", "cpu"],
        "expected WxH",
    ),
    (
        &["render", "--precision", "f16", "--backend", "cpu"],
        "unknown precision",
    ),
    (
        &["render", "--aov", "normals", "--backend", "cpu"],
        "unknown AOV",
    ),
    (
        &[
            "render",
            "--size",
            "8x8",
            "-o",
            "out.gif",
            "--backend",
            "cpu",
        ],
        "unsupported output format",
    ),
    (
        &[
            "render",
            "--size",
            "8x8",
            "-o",
            "no/such/dir/out.png",
            "--backend",
            "cpu",
        ],
        "cannot write no/such/dir/out.png",
    ),
    (
        &[
            "render",
            "--size",
            "8x8",
            "--workgroup",
            "33x33",
            "-o",
            "w.png",
        ],
        "exceeds maxComputeWorkGroupInvocations",
    ),
];

#[test]
fn bad_input_gives_a_clear_error_and_non_zero_exit() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("broken.ron"), "Scene(\n  camera: (eye: (0.0, 0.0, -3.0), target: (0.0, 0.0, 0.0)),\n  lights: [Point(position: (1.0, 1.0, 1.0))],\n  root: Sphere(radus: 1.0),\n)\n").unwrap();
    std::fs::write(dir.path().join("bad.ron"), "Scene(camera: (eye: (0.0, 0.0, -3.0), target: (0.0, 0.0, 0.0)), lights: [Point(position: (1.0, 1.0, 1.0))], root: Union([Sphere(radius: 1.0), Sphere(radius: 1.0), Twist(axis: Y, rate: inf, child: Sphere(radius: 1.0))]))").unwrap();
    let cases = BAD_INPUT;
    for (args, needle) in cases {
        let o = sdfmarch(dir.path(), args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} should fail:\n{t}");
        assert!(t.contains(needle), "{args:?}: expected {needle:?} in:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
        // No note of idle SIMD lanes before a workgroup the device refuses.
        assert!(
            !t.contains("note: workgroup"),
            "{args:?}: a note first:\n{t}"
        );
    }
    // Nothing was written: no folder `-`, no `-.csv`, no part under an image's name.
    for name in ["-", "-.csv", "-.json", "-.png", "x.png", "x.EXR"] {
        assert!(!dir.path().join(name).exists(), "{name} was written");
    }
}

#[test]
fn vulkan_is_the_default_backend_and_matches_the_cpu_render() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(
        dir.path(),
        &["render", "--size", "97x61", "-o", "vk.exr", "--validation"],
    );
    assert!(o.status.success(), "{}", text(&o));
    let t = text(&o);
    assert!(
        t.contains("vulkan f32") && t.contains("compile") && t.contains("GPU"),
        "{t}"
    );
    assert!(t.contains("0 warnings or errors"), "{t}");
    let vk = image::open(dir.path().join("vk.exr")).unwrap().to_rgba32f();
    let cpu = sdfmarch::cpu::render(
        &sdfmarch::scene::Scene::seed(),
        97,
        61,
        sdfmarch::Precision::F32,
        &|_| {},
    );
    let worst = vk
        .pixels()
        .zip(&cpu.color)
        .map(|(a, b)| (0..3).map(|k| (a.0[k] - b[k]).abs()).fold(0.0f32, f32::max))
        .fold(0.0f32, f32::max);
    assert!(worst < 2e-4, "Vulkan and CPU renders differ by {worst}");
}

#[test]
fn devices_lists_lavapipe_and_bad_device_flags_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["devices"]);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in ["[0]", "driver", "UUID", "f64", "subgroup", "timestamps"] {
        assert!(t.contains(needle), "missing {needle:?} in:\n{t}");
    }
    let cases: &[(&[&str], &str)] = &[
        (
            &["render", "--device", "no-such-gpu", "--size", "8x8"],
            "no-such-gpu",
        ),
        (
            &["render", "--device", "7", "--size", "8x8"],
            "available devices",
        ),
        (
            &["render", "--workgroup", "2048x1", "--size", "8x8"],
            "2048",
        ),
        (&["render", "--workgroup", "64x64", "--size", "8x8"], "1024"),
        (
            &["render", "--workgroup", "0x8", "--size", "8x8"],
            "at least 1",
        ),
        (&["render", "--tile", "0x8", "--size", "8x8"], "at least 1"),
    ];
    for (args, needle) in cases {
        let o = sdfmarch(dir.path(), args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} should fail:\n{t}");
        assert!(t.contains(needle), "{args:?}: expected {needle:?} in:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
        // No note of idle SIMD lanes before a workgroup the device refuses.
        assert!(
            !t.contains("note: workgroup"),
            "{args:?}: a note first:\n{t}"
        );
    }
}

#[test]
fn info_emits_the_kernel_as_glsl_and_spirv() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["info", "--emit", "glsl"]);
    let glsl = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(
        o.status.success() && glsl.contains("#version 430") && glsl.contains("map("),
        "{}",
        text(&o)
    );
    // The kernel a render to a PNG runs (the colour record) unless told the full one; without
    // --emit, --record is refused.
    let colour = "#define SDF_COLOUR_RECORD";
    let full = sdfmarch(dir.path(), &["info", "--emit", "glsl", "--record", "full"]);
    let full = String::from_utf8_lossy(&full.stdout).to_string();
    assert!(glsl.contains(colour) && !full.contains(colour) && full.contains("map("));
    let t = text(&sdfmarch(dir.path(), &["info", "--record", "full"]));
    assert!(t.contains("error: --record is the emitted kernel's"), "{t}");
    let o = sdfmarch(
        dir.path(),
        &[
            "info",
            "--emit",
            "spirv",
            "-o",
            "kernel.spv",
            "--precision",
            "f64",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let bytes = std::fs::read(dir.path().join("kernel.spv")).unwrap();
    assert_eq!(&bytes[..4], &0x0723_0203u32.to_le_bytes(), "SPIR-V magic");
    // Without -o the SPIR-V goes to the standard output (a pipe here, not a terminal).
    let o = sdfmarch(dir.path(), &["info", "--emit", "spirv"]);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(
        &o.stdout[..4],
        &0x0723_0203u32.to_le_bytes(),
        "SPIR-V magic"
    );
}

#[test]
fn a_second_render_takes_the_kernel_from_the_cache() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["render", "--size", "64x48", "-o", "a.png"];
    let first = sdfmarch(dir.path(), &args);
    assert!(first.status.success(), "{}", text(&first));
    assert!(
        text(&first).contains("compile (scene to pipeline ready)"),
        "{}",
        text(&first)
    );
    assert!(
        text(&first).contains("generated and compiled"),
        "{}",
        text(&first)
    );
    let second = sdfmarch(dir.path(), &args);
    assert!(second.status.success(), "{}", text(&second));
    assert!(
        text(&second).contains("SPIR-V from the kernel cache"),
        "{}",
        text(&second)
    );
    assert!(
        dir.path()
            .join(".cache/kernels/pipeline-cache.bin")
            .is_file()
    );
    let fresh = sdfmarch(
        dir.path(),
        &["render", "--size", "64x48", "-o", "b.png", "--no-cache"],
    );
    assert!(
        text(&fresh).contains("generated and compiled"),
        "{}",
        text(&fresh)
    );
    assert_eq!(
        std::fs::read(dir.path().join("a.png")).unwrap(),
        std::fs::read(dir.path().join("b.png")).unwrap()
    );
}

#[test]
fn stability_refuses_bad_values_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    for (args, needle) in [
        (vec!["stability", "--size", "0x10"], "at least 1"),
        (
            vec![
                "stability",
                "--device",
                "no-such-gpu",
                "--case",
                "stiff/bend",
            ],
            "no-such-gpu",
        ),
        (
            vec!["stability", "--case", "no-such-case"],
            "no case matches",
        ),
        (
            vec!["stability", "--scenes", "/nonexistent-dir"],
            "nonexistent-dir",
        ),
        (
            vec!["stability", "--json", "/nonexistent-dir/s.json"],
            "s.json",
        ),
        (
            vec![
                "stability",
                "--workgroup",
                "4096x4096",
                "--case",
                "stiff/bend",
            ],
            "workgroup",
        ),
    ] {
        common::assert_refused(dir.path(), &args, needle);
    }
}

/// `sdfmarch bench` measures, by default, the cases the performance issue names: the seed at
/// 1024×768 and the scaled scenes of 1, 16, 256 and 4096 primitives.
#[test]
fn render_names_its_output_after_the_scene_and_quiet_prints_nothing_but_errors() {
    let dir = tempfile::tempdir().unwrap();
    let scene = scene_path("primitives.ron");
    let o = sdfmarch(
        dir.path(),
        &["render", &scene, "--backend", "cpu", "--size", "16x12"],
    );
    assert!(o.status.success(), "{}", text(&o));
    let img = image::open(dir.path().join("primitives.png")).unwrap();
    assert_eq!((img.width(), img.height()), (16, 12));
    assert!(
        !dir.path().join("seed.png").exists(),
        "seed.png written for another scene"
    );
    // The headline rate is the render's, compilation excluded, and the line says so.
    assert!(text(&o).contains("Mrays/s (render "), "{}", text(&o));
    assert!(text(&o).contains("compile excluded"), "{}", text(&o));
    let quiet = sdfmarch(
        dir.path(),
        &[
            "--quiet", "render", &scene, "--size", "16x12", "--aov", "depth", "-o", "q.png",
        ],
    );
    assert!(quiet.status.success(), "{}", text(&quiet));
    assert!(
        quiet.stdout.is_empty() && quiet.stderr.is_empty(),
        "--quiet printed: {}",
        text(&quiet)
    );
    assert!(dir.path().join("q.png").exists() && dir.path().join("q.depth.png").exists());
    // An error still reaches the terminal, with its status.
    let bad = sdfmarch(dir.path(), &["render", "missing.ron", "-q"]);
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad));
    assert!(
        text(&bad).contains("error: ") && text(&bad).contains("missing.ron"),
        "{}",
        text(&bad)
    );
}

/// `info --emit glsl` writes a file that glslangValidator (glslang-tools, installed by
/// scripts/install-deps.sh) compiles for Vulkan as it is, with no include path.
#[test]
fn emitted_glsl_compiles_with_glslang_validator_as_is() {
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(dir.path(), &["info", "--emit", "glsl", "-o", "k.comp"]);
    assert!(o.status.success(), "{}", text(&o));
    let v = std::process::Command::new("glslangValidator")
        .args(["-V", "--target-env", "vulkan1.1", "-o", "k.spv", "k.comp"])
        .current_dir(dir.path())
        .output();
    let v = v.unwrap_or_else(|e| {
        panic!("glslangValidator: {e} (install glslang-tools: scripts/install-deps.sh)")
    });
    assert!(
        v.status.success(),
        "glslangValidator refused the emitted GLSL: {}",
        text(&v)
    );
    let spv = std::fs::read(dir.path().join("k.spv")).unwrap();
    assert_eq!(&spv[..4], &0x0723_0203u32.to_le_bytes(), "SPIR-V magic");
    let d = sdfmarch(
        dir.path(),
        &["info", "--emit", "spirv", "--debug-info", "-o", "d.spv"],
    );
    assert!(d.status.success(), "{}", text(&d));
    let plain = sdfmarch(dir.path(), &["info", "--emit", "spirv", "-o", "p.spv"]);
    assert!(plain.status.success(), "{}", text(&plain));
    let size = |f: &str| std::fs::metadata(dir.path().join(f)).unwrap().len();
    assert!(
        size("d.spv") > size("p.spv"),
        "--debug-info adds names and lines"
    );
}

#[test]
fn a_large_scene_says_on_a_terminal_that_it_is_being_read_and_prepared() {
    // `script` gives the command a terminal (indicatif draws only on one); the progress is
    // shown from the first moment (SDFMARCH_PROGRESS_AFTER_MS=0) instead of after 400 ms.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("grid.ron"), common::sphere_grid(20_000)).unwrap();
    let bin = env!("CARGO_BIN_EXE_sdfmarch");
    let run = |extra: &str| {
        let o = std::process::Command::new("script")
            .args([
                "-qec",
                &format!("{bin} render grid.ron --size 16x12 --no-cache{extra}"),
                "/dev/null",
            ])
            .current_dir(dir.path())
            .env("SDFMARCH_PROGRESS_AFTER_MS", "0")
            .stdin(std::process::Stdio::null())
            .output()
            .expect("run script (util-linux)");
        assert!(o.status.success(), "{}", text(&o));
        text(&o)
    };
    let t = run("");
    assert!(
        t.contains("reading the scene grid.ron (1.") && t.contains("MiB: parse, validate)"),
        "{t}"
    );
    assert!(
        t.contains("preparing the kernel of 20000 primitives"),
        "{t}"
    );
    let quiet = run(" --quiet");
    assert!(!quiet.contains("reading the scene"), "{quiet}");
}

#[test]
fn a_scene_whose_kernel_code_would_take_minutes_to_compile_is_refused_at_once() {
    // 500 rotated boxes cannot be grouped: ~300 KiB of GLSL, which shaderc takes minutes over.
    let items: Vec<String> = (0..500)
        .map(|i| {
            format!(
                "Translate(offset: ({}, 0.0, {}), child: Rotate(axis: (0.0, 1.0, 0.0), \
                 degrees: {}.0, child: Box(half: (0.3, 0.3, 0.3))))",
                i % 23,
                i / 23,
                i * 7 % 90
            )
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    let scene = format!(
        "Scene(camera: (eye: (0.0, 30.0, -60.0), target: (0.0, 0.0, 0.0), fov: 50.0), \
         lights: [Point(position: (-4.0, 7.0, -6.0), color: (1.0, 1.0, 1.0), intensity: 1.0)], \
         root: Union([{}]))",
        items.join(",\n")
    );
    std::fs::write(dir.path().join("boxes.ron"), scene).unwrap();
    for args in [
        &["render", "boxes.ron", "--size", "16x12"][..],
        &["info", "boxes.ron", "--emit", "spirv", "-o", "k.spv"][..],
    ] {
        let o = sdfmarch(dir.path(), args);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {t}");
        assert!(
            t.contains("KiB of GLSL") && t.contains("at most 256 KiB"),
            "{args:?}: {t}"
        );
    }
}

#[test]
fn a_shard_reports_the_rays_per_second_of_its_own_pixels() {
    // A third of a 64×48 image: its rays per second are of its 1024 pixels, not the image's
    // 3072 (the summary said 41 870 Mrays/s for a shard of a 65535² image).
    let dir = tempfile::tempdir().unwrap();
    let o = sdfmarch(
        dir.path(),
        &[
            "render",
            "--size",
            "64x48",
            "--tile",
            "16x16",
            "--shard",
            "1/3",
            "-o",
            "s.sdfpart",
            "--json",
            "r.json",
        ],
    );
    assert!(o.status.success(), "{}", text(&o));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    let pixels = json["hit_pixels"].as_u64().unwrap() + json["missed_pixels"].as_u64().unwrap();
    assert_eq!(pixels, 1024);
    let rays = json["mrays_per_s"].as_f64().unwrap() * json["render_s"].as_f64().unwrap() * 1e6;
    assert!((rays - 1024.0).abs() < 1.0, "{rays} rays for 1024 pixels");
}

#[test]
fn png_compression_keeps_the_pixels_and_is_refused_where_no_png_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let render = |extra: &[&str]| {
        let mut args = vec!["render", "--backend", "cpu", "--size", "64x48"];
        args.extend_from_slice(extra);
        sdfmarch(d, &args)
    };
    for (name, level) in [
        ("fast.png", None),
        ("balanced.png", Some("balanced")),
        ("best.png", Some("best")),
    ] {
        let mut args = vec!["-o", name];
        if let Some(l) = level {
            args.extend(["--png-compression", l]);
        }
        let o = render(&args);
        assert!(o.status.success(), "{}", text(&o));
    }
    let pixels = |name: &str| image::open(d.join(name)).unwrap().to_rgb8();
    assert_eq!(pixels("fast.png"), pixels("balanced.png"));
    assert_eq!(pixels("fast.png"), pixels("best.png"));
    let size = |name: &str| std::fs::metadata(d.join(name)).unwrap().len();
    assert!(
        size("balanced.png") < size("fast.png"),
        "{} {}",
        size("balanced.png"),
        size("fast.png")
    );
    // No PNG to compress: refused before any render, naming the flag.
    for args in [
        &["-o", "x.exr", "--png-compression", "best"][..],
        &[
            "--shard",
            "1/2",
            "-o",
            "x.sdfpart",
            "--png-compression",
            "fast",
        ][..],
    ] {
        let o = render(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", text(&o));
        assert!(
            text(&o).contains("--png-compression"),
            "{args:?}: {}",
            text(&o)
        );
    }
    assert!(!d.join("x.exr").exists() && !d.join("x.sdfpart").exists());
    let o = sdfmarch(
        d,
        &[
            "merge",
            "x.sdfpart",
            "-o",
            "m.exr",
            "--png-compression",
            "best",
        ],
    );
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("EXR"), "{}", text(&o));
}

/// `render` of a PNG alone has the kernel write colour records (colour, steps, outcome), and
/// a render whose outputs need more (heat maps of depth, an EXR) the full record: the PNGs of
/// both are the same bytes, and so are the counts the summary prints.
#[test]
fn a_png_render_writes_colour_records_and_draws_what_the_full_record_draws() {
    let dir = tempfile::tempdir().unwrap();
    let seed = scene_path("seed.ron");
    let run = |extra: &[&str]| {
        let mut args = vec!["render", seed.as_str(), "--size", "64x48"];
        args.extend_from_slice(extra);
        let o = sdfmarch(dir.path(), &args);
        assert!(o.status.success(), "{}", text(&o));
        // "(N hit, M missed, K out of steps)"
        let out = text(&o);
        let line = out
            .lines()
            .find(|l| l.contains(" hit, "))
            .unwrap()
            .to_string();
        let at = line.find(" hit, ").unwrap();
        let open = line[..at].rfind('(').unwrap();
        let close = open + line[open..].find(')').unwrap();
        line[open..=close].to_string()
    };
    let colour = run(&["-o", "a.png"]);
    let full = run(&["-o", "b.png", "--aov", "depth"]);
    assert_eq!(colour, full, "the summary's counts");
    let a = std::fs::read(dir.path().join("a.png")).unwrap();
    assert_eq!(a, std::fs::read(dir.path().join("b.png")).unwrap());
    run(&["-o", "c.exr"]);
    let exr = image::open(dir.path().join("c.exr")).unwrap().to_rgba32f();
    assert_eq!((exr.width(), exr.height()), (64, 48));
    // Two kernels in the cache: the colour record's and the full record's.
    let kernels = std::fs::read_dir(dir.path().join(".cache/kernels/spirv"))
        .map(|d| d.count())
        .unwrap_or(0);
    assert_eq!(kernels, 2, "one kernel per record");
}
