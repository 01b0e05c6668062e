//! Items 4, 6 and 9: `--emit` never takes the scene, input is bounded and never waited on, one
//! depth limit, values the render precision loses are refused by path, a BOM is fine, flags of
//! the other backend are refused, `--fence-timeout`, the loader's variables in the no-driver
//! error.

use sdfmarch::scene::Scene;

use super::*;

#[test]
fn info_emit_never_takes_the_scene_as_its_output() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mine = d.join("mine.ron");
    std::fs::copy(scene_path("primitives.ron"), &mine).unwrap();
    let before = std::fs::read(&mine).unwrap();
    let o = run(d, &["info", "--emit", "spirv", "mine.ron"]);
    assert_ok(&o);
    assert_eq!(
        std::fs::read(&mine).unwrap(),
        before,
        "mine.ron was overwritten"
    );
    assert_eq!(
        &o.stdout[..4],
        &0x0723_0203u32.to_le_bytes(),
        "no SPIR-V on stdout"
    );
    let seed = run(d, &["info", "--emit", "glsl"]);
    let glsl = run(d, &["info", "--emit", "glsl", "mine.ron"]);
    assert_ok(&glsl);
    assert_ne!(
        glsl.stdout, seed.stdout,
        "`--emit glsl mine.ron` printed the seed's kernel"
    );
    let o = run(d, &["info", "mine.ron", "--emit", "spirv", "-o", "k.spv"]);
    assert_ok(&o);
    let k = std::fs::read(d.join("k.spv")).unwrap();
    assert_eq!(&k[..4], &0x0723_0203u32.to_le_bytes());
}

/// `sdfmarch ARGS` under a virtual memory cap (2 GiB), at most 20 s.
fn capped(dir: &Path, args: &[&str]) -> Output {
    let mut c = Command::new("sh");
    c.arg("-c")
        .arg("ulimit -v 2097152 && exec \"$0\" \"$@\"")
        .arg(env!("CARGO_BIN_EXE_sdfmarch"))
        .args(args)
        .current_dir(dir)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = c.spawn().unwrap();
    wait_bounded(child, Duration::from_secs(20), &args.join(" "))
}

#[test]
fn endless_and_blocking_inputs_are_refused_by_name_at_once() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = capped(d, &["info", "/dev/zero"]);
    assert_error(&o, &["/dev/zero is a character device"]);
    let fifo = d.join("pipe.ron");
    let ok = Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success();
    assert!(ok);
    let o = capped(d, &["info", "pipe.ron"]);
    assert_error(&o, &["pipe.ron is a FIFO"]);
    let o = capped(d, &["info", "."]);
    assert_error(&o, &["is a folder"]);
}

#[test]
fn scene_files_over_the_size_limit_are_refused_unless_it_is_raised() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut text = Scene::SEED_RON.as_bytes().to_vec();
    text.resize(65 << 20, b' ');
    std::fs::write(d.join("big.ron"), &text).unwrap();
    let o = run(d, &["info", "big.ron"]);
    assert_error(
        &o,
        &[
            "big.ron is larger than the limit",
            "64 MiB",
            "--max-scene-mib",
        ],
    );
    let o = run(d, &["info", "big.ron", "--max-scene-mib", "80"]);
    assert_ok(&o);
}

/// A chain of `n` nodes of one kind above a sphere, in RON.
fn chain(kind: &str, n: usize) -> String {
    let (open, close) = match kind {
        "Union" | "Intersection" => (format!("{kind}(["), "])".to_string()),
        "SmoothUnion" => ("SmoothUnion(k: 0.1, children: [".into(), "])".into()),
        "Subtract" => (
            "Subtract(base: ".into(),
            ", cut: Sphere(radius: 0.1))".into(),
        ),
        "Translate" => (
            "Translate(offset: (0.0, 0.0, 0.001), child: ".into(),
            ")".into(),
        ),
        "Rotate" => (
            "Rotate(axis: (0.0, 1.0, 0.0), degrees: 1.0, child: ".into(),
            ")".into(),
        ),
        "Scale" => ("Scale(factor: 1.0, child: ".into(), ")".into()),
        "Round" => ("Round(radius: 0.0, child: ".into(), ")".into()),
        "Mirror" => ("Mirror(axis: X, child: ".into(), ")".into()),
        "Material" => (
            "Material(material: (color: (0.5, 0.5, 0.5)), child: ".into(),
            ")".into(),
        ),
        other => panic!("no chain form for {other}"),
    };
    let mut s = String::new();
    for _ in 0..n {
        s.push_str(&open);
    }
    s.push_str("Sphere(radius: 1.0)");
    for _ in 0..n {
        s.push_str(&close);
    }
    format!(
        "Scene(camera: (eye: (0.0, 0.0, -5.0), target: (0.0, 0.0, 0.0)), \
         lights: [Point(position: (-4.0, 6.0, -5.0))], root: {s})"
    )
}

const CHAIN_KINDS: [&str; 10] = [
    "Union",
    "Intersection",
    "SmoothUnion",
    "Subtract",
    "Translate",
    "Rotate",
    "Scale",
    "Round",
    "Mirror",
    "Material",
];

#[test]
fn one_depth_limit_of_200_levels_for_the_reader_and_validation() {
    for kind in CHAIN_KINDS {
        let ok = Scene::from_ron_str(&chain(kind, 200), "deep.ron");
        assert!(ok.is_ok(), "{kind} × 200: {}", ok.unwrap_err());
        let e = Scene::from_ron_str(&chain(kind, 201), "deep.ron")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("root.") && e.contains("deeper than 200 levels"),
            "{kind} × 201: {e}"
        );
    }
    // Far deeper than any tree: the reader's own limit, in the same words.
    let e = Scene::from_ron_str(&chain("Union", 5000), "deep.ron")
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("deep.ron:1:") && e.contains("at most 200") && !e.contains("ron::Options"),
        "{e}"
    );
}

#[test]
fn deep_scenes_have_their_own_hash_and_render_on_both_backends() {
    let a = Scene::from_ron_str(&chain("Translate", 200), "a").unwrap();
    let b = Scene::from_ron_str(
        &chain("Translate", 200).replace("radius: 1.0", "radius: 0.9"),
        "b",
    )
    .unwrap();
    assert_ne!(
        a.content_hash(),
        b.content_hash(),
        "two deep scenes share a cache key"
    );
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Subtract and SmoothUnion: their node-path comments, counted in the kernel's size, grew
    // with the square of the depth and refused them on Vulkan (857 KiB at 199 levels).
    for kind in ["Union", "Translate", "Subtract", "SmoothUnion"] {
        std::fs::write(d.join("deep.ron"), chain(kind, 200)).unwrap();
        for backend in ["cpu", "vulkan"] {
            let o = run(
                d,
                &[
                    "render",
                    "deep.ron",
                    "--backend",
                    backend,
                    "--size",
                    "8x6",
                    "-o",
                    "d.png",
                ],
            );
            assert!(o.status.success(), "{kind} on {backend}: {}", text(&o));
        }
    }
}

#[test]
fn values_the_render_precision_loses_are_refused_by_node_path() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scene = |k: &str| {
        format!(
            "Scene(camera: (eye: (0.0, 0.0, -5.0), target: (0.0, 0.0, 0.0)), \
             lights: [Point(position: (-4.0, 6.0, -5.0))], root: SmoothUnion(k: {k}, \
             children: [Sphere(radius: 1.0), Translate(offset: (1.0, 0.0, 0.0), \
             child: Sphere(radius: 0.7))]))"
        )
    };
    std::fs::write(d.join("k308.ron"), scene("1e-308")).unwrap();
    std::fs::write(d.join("k39.ron"), scene("1e-39")).unwrap();
    let f32_cpu = [
        "render",
        "k308.ron",
        "--backend",
        "cpu",
        "--size",
        "8x6",
        "-o",
        "x.png",
    ];
    assert_error(
        &run(d, &f32_cpu),
        &["root.smooth_union.k", "vanishes in f32"],
    );
    let f32_gpu = ["render", "k308.ron", "--size", "8x6", "-o", "x.png"];
    assert_error(
        &run(d, &f32_gpu),
        &["root.smooth_union.k", "vanishes in f32"],
    );
    let o = run(
        d,
        &[
            "compare", "k308.ron", "--size", "8x6", "--side", "cpu:f32", "--side", "cpu:f64",
        ],
    );
    assert_error(&o, &["root.smooth_union.k", "vanishes in f32"]);
    // 1e-39 is below f32's normal numbers but fine in f64.
    let f64_cpu = [
        "render",
        "k39.ron",
        "--backend",
        "cpu",
        "--precision",
        "f64",
        "--size",
        "8x6",
        "-o",
        "x.png",
    ];
    assert_ok(&run(d, &f64_cpu));
    assert_eq!(pixels(&d.join("x.png")).len(), 8 * 6 * 3);
}

#[test]
fn a_byte_order_mark_is_accepted() {
    let text = format!("\u{feff}{}", Scene::SEED_RON);
    let s = Scene::from_ron_str(&text, "bom.ron").unwrap();
    assert_eq!(s, Scene::seed());
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bom.ron"), text).unwrap();
    assert_ok(&run(dir.path(), &["info", "bom.ron"]));
}

#[test]
fn vulkan_only_flags_are_refused_with_the_cpu_backend() {
    let dir = tempfile::tempdir().unwrap();
    for flag in [
        &["--tile", "8x8"][..],
        &["--workgroup", "4x4"],
        &["--device", "0"],
        &["--kernel", "all-features"],
        &["--fence-timeout", "5"],
        &["--no-cache"],
    ] {
        let mut args = vec!["render", "--backend", "cpu", "--size", "8x6", "-o", "x.png"];
        args.extend_from_slice(flag);
        assert_error(&run(dir.path(), &args), &[flag[0], "--backend vulkan"]);
    }
}

#[test]
fn the_fence_timeout_is_a_flag_and_names_the_tile() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = run(
        d,
        &[
            "render",
            "--no-cache",
            "--size",
            "64x48",
            "--fence-timeout",
            "0.000001",
            "-o",
            "x.png",
        ],
    );
    assert_error(&o, &["fence timeout", "tile (x=0, y=0", "--fence-timeout"]);
    assert!(!d.join("x.png").exists());
    for bad in ["0", "-1", "1e300", "soon"] {
        let flag = format!("--fence-timeout={bad}");
        let o = run(d, &["render", &flag, "-o", "x.png"]);
        assert_error(&o, &["--fence-timeout"]);
    }
    assert_ok(&run(
        d,
        &[
            "render",
            "--size",
            "8x6",
            "--fence-timeout",
            "120",
            "-o",
            "x.png",
        ],
    ));
}

#[test]
fn the_no_driver_error_names_the_loader_variables() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sdfmarch"))
        .arg("devices")
        .current_dir(dir.path())
        .env("VK_ICD_FILENAMES", "/nope.json")
        .env_remove("VK_DRIVER_FILES")
        .env_remove("VK_ADD_DRIVER_FILES")
        .env_remove("SDFMARCH_VALIDATION")
        .output()
        .unwrap();
    assert_error(
        &o,
        &["VK_ICD_FILENAMES=/nope.json", "no such file: /nope.json"],
    );
    assert!(!text(&o).contains("apt-get install"), "{}", text(&o));
}
