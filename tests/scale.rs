//! Scale: a large render streams its image with bounded host memory (peak RSS of a child
//! process, not a time), shards rendered in parallel merge into the single render's bytes, bad
//! sets of shards are refused by name, the EXR carries every AOV as a float or u32 channel (read
//! back with the `exr` crate), the PNG has its sRGB chunk, and a scene of 50 000 primitives
//! renders within a bounded resident set (docs/scale.md).

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use sdfmarch::frame::codec::read_frame_file;
use sdfmarch::frame::output::write_image;

#[path = "common/mod.rs"]
mod common;

/// A cheap scene: one sphere, few steps, no AO, so a large image renders in seconds.
const SPHERE: &str = "Scene(
    camera: (eye: (0.0, 0.0, -4.0), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), fov: 30.0),
    lights: [Point(position: (-4.0, 6.0, -6.0), color: (1.0, 1.0, 1.0), intensity: 1.0)],
    background: Gradient(top: (0.35, 0.45, 0.7), bottom: (0.05, 0.05, 0.08)),
    ambient: (0.2, 0.2, 0.2),
    exposure: 1.6,
    settings: (max_steps: 32, ao: None),
    root: Sphere(radius: 1.0),
)";

fn sdfmarch() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sdfmarch"))
}

fn run_ok(dir: &Path, args: &[&str]) -> String {
    let out = sdfmarch().args(args).current_dir(dir).output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(out.status.success(), "sdfmarch {}: {text}", args.join(" "));
    text
}

/// Runs `sdfmarch args` and returns (exit code, stderr).
fn run_err(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let out = sdfmarch().args(args).current_dir(dir).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// The high-water mark of a child's resident set (`VmHWM` of /proc/PID/status), in KiB,
/// sampled until it exits (the mark only grows, so the last sample is the peak up to then).
fn peak_rss_kib(mut cmd: Command) -> (u64, std::process::ExitStatus) {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let status_file = format!("/proc/{}/status", child.id());
    let mut peak = 0;
    loop {
        if let Ok(text) = std::fs::read_to_string(&status_file) {
            let hwm = text
                .lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok());
            peak = peak.max(hwm.unwrap_or(0));
        }
        if let Some(status) = child.try_wait().unwrap() {
            return (peak, status);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_large_render_streams_its_image_within_a_bounded_resident_set() {
    // 8192 pixels wide: the whole-frame path held ~60 B a pixel (records and frame), ~540 MB at
    // 1024 rows; streaming holds the rows in flight (one row of tiles, 256 rows: 8192 × 256 ×
    // 41 B = 86 MB with every channel, as an EXR needs, half that for a PNG's colour-only
    // frame), so three times the rows cost no more, and the process stays within a bound,
    // driver included (measured at stop 31, lavapipe: PNG 174 MiB, EXR 250 MiB, 264 MiB when
    // LLVM compiles the kernel in the process).
    const SLACK_KIB: u64 = 32 * 1024;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sphere.ron"), SPHERE).unwrap();
    for (out, bound_mib) in [("big.png", 256), ("big.exr", 320)] {
        let peak = |rows: u32| {
            let mut cmd = sdfmarch();
            let size = format!("8192x{rows}");
            cmd.current_dir(dir.path())
                .args(["render", "sphere.ron", "--size", &size, "-o", out]);
            let (kib, status) = peak_rss_kib(cmd);
            assert!(status.success(), "render {size} -o {out}: {status}");
            assert!(kib > 0, "no VmHWM read for the child");
            let len = std::fs::metadata(dir.path().join(out)).unwrap().len();
            assert!(len > 0, "{out} is empty");
            kib
        };
        let (short, tall) = (peak(512), peak(1536));
        assert!(
            tall <= short + SLACK_KIB,
            "-o {out}: peak RSS {} MiB at 8192x1536 against {} MiB at 8192x512: the memory \
             grows with the rows",
            tall / 1024,
            short / 1024
        );
        assert!(
            tall <= bound_mib * 1024,
            "render 8192x1536 -o {out}: peak RSS {} MiB > {bound_mib} MiB",
            tall / 1024
        );
    }
    let img = image::open(dir.path().join("big.png")).unwrap();
    assert_eq!((img.width(), img.height()), (8192, 1536));
}

#[test]
fn the_largest_image_is_accepted_and_a_share_of_it_renders_within_a_bounded_resident_set() {
    // 65535×65535 (--size takes up to 65536 a side): nothing is sized by the whole image. One
    // shard of 4096 (16 rows of 256×16 tiles, a million pixels) renders and writes its part
    // file within the same 256 MiB bound.
    const BOUND_KIB: u64 = 256 * 1024;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("sphere.ron"), SPHERE).unwrap();
    let mut cmd = sdfmarch();
    cmd.current_dir(dir.path()).args([
        "render",
        "sphere.ron",
        "--size",
        "65535x65535",
        "--tile",
        "256x16",
        "--shard",
        "1/4096",
        "-o",
        "share.sdfpart",
    ]);
    let (kib, status) = peak_rss_kib(cmd);
    assert!(
        status.success(),
        "render 65535x65535 --shard 1/4096: {status}"
    );
    assert!(
        kib > 0 && kib <= BOUND_KIB,
        "peak RSS {} MiB > {} MiB",
        kib / 1024,
        BOUND_KIB / 1024
    );
    let part = std::fs::read(dir.path().join("share.sdfpart")).unwrap();
    // 16 rows of 65535 pixels at 41 bytes a pixel, and a header.
    assert!(part.len() as u64 >= 16 * 65535 * 41, "{} bytes", part.len());
}

/// Renders `args` in `shards` shards with `xargs -P`, merges them to PNG and EXR and checks
/// both are byte-identical to the single render's.
fn shards_match_the_single_render(dir: &Path, args: &[&str], shards: u32) {
    let mut whole = args.to_vec();
    whole.extend(["-o", "whole.png"]);
    run_ok(dir, &whole);
    let mut whole = args.to_vec();
    whole.extend(["-o", "whole.exr"]);
    run_ok(dir, &whole);
    let list: String = (1..=shards).map(|i| format!("{i}\n")).collect();
    let mut xargs = Command::new("xargs")
        .args(["-P", "4", "-I{}", env!("CARGO_BIN_EXE_sdfmarch")])
        .args(args)
        .args([
            "--shard",
            &format!("{{}}/{shards}"),
            "-o",
            "part-{}.sdfpart",
        ])
        .current_dir(dir)
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write as _;
    xargs
        .stdin
        .take()
        .unwrap()
        .write_all(list.as_bytes())
        .unwrap();
    let out = xargs.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "xargs -P: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Given in reverse order: merge sorts them by shard.
    let parts: Vec<String> = (1..=shards)
        .rev()
        .map(|i| format!("part-{i}.sdfpart"))
        .collect();
    for image in ["merged.png", "merged.exr"] {
        let mut merge = vec!["merge"];
        merge.extend(parts.iter().map(String::as_str));
        merge.extend(["-o", image]);
        run_ok(dir, &merge);
        let ext = &image[7..];
        let a = std::fs::read(dir.join(format!("whole.{ext}"))).unwrap();
        let b = std::fs::read(dir.join(image)).unwrap();
        assert!(
            a == b,
            "{args:?} in {shards} shards: merged .{ext} ({} bytes) differs from the single \
             render's ({} bytes), first at byte {:?}",
            b.len(),
            a.len(),
            a.iter().zip(&b).position(|(x, y)| x != y)
        );
    }
}

#[test]
fn shards_run_in_parallel_merge_into_the_single_render_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    // Vulkan: 5 tile rows of 32 in 4 shards (one shard of 2 tile rows); a width that is not a
    // multiple of the tile.
    shards_match_the_single_render(
        dir.path(),
        &["render", "--size", "150x130", "--tile", "32x32"],
        4,
    );
    // The CPU reference (tile rows of 64): 3 shards of a 72x150 image.
    let dir = tempfile::tempdir().unwrap();
    shards_match_the_single_render(
        dir.path(),
        &["render", "--backend", "cpu", "--size", "72x150"],
        3,
    );
}

/// A part with any byte changed (magic, header, pixels, the checksum) is refused by name and
/// leaves no image; before the checksum (format version 2) a changed pixel merged silently.
#[test]
fn a_damaged_part_is_refused_by_name_wherever_the_byte_is() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for i in 1..=2 {
        let shard = format!("{i}/2");
        let out = format!("p{i}.sdfpart");
        run_ok(
            d,
            &[
                "render",
                "--backend",
                "cpu",
                "--size",
                "16x128",
                "--shard",
                &shard,
                "-o",
                &out,
            ],
        );
    }
    run_ok(d, &["merge", "p1.sdfpart", "p2.sdfpart", "-o", "good.png"]);
    let bytes = std::fs::read(d.join("p2.sdfpart")).unwrap();
    let n = bytes.len();
    let header = u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize;
    let body = 12 + header;
    // The CPU's tile rows are 64 high: shard 2 holds rows 64..128.
    assert_eq!(n, body + 64 * 16 * 41 + 32, "rows 64..128 and the checksum");
    let mut offsets = vec![7, 20, body, body + 1000, n - 33, n - 1];
    offsets.push(body + (n - body) / 2);
    for at in offsets {
        let mut flipped = bytes.clone();
        flipped[at] ^= if at == 7 { 0x01 } else { 0x5a };
        std::fs::write(d.join("flip.sdfpart"), &flipped).unwrap();
        let (code, err) = run_err(d, &["merge", "p1.sdfpart", "flip.sdfpart", "-o", "mm.png"]);
        assert_eq!(
            code,
            Some(2),
            "byte {at} of {n} changed: exit {code:?}: {err}"
        );
        assert!(err.contains("flip.sdfpart"), "byte {at}: {err}");
        assert!(!d.join("mm.png").exists(), "byte {at} left an image");
    }
    // A part of format version 2 (no checksum) is refused by its version.
    let mut old = bytes.clone();
    old[7] = b'2';
    std::fs::write(d.join("old.sdfpart"), &old).unwrap();
    let (code, err) = run_err(d, &["merge", "p1.sdfpart", "old.sdfpart", "-o", "mm.png"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("old.sdfpart") && err.contains("format version 2"),
        "{err}"
    );
}

#[test]
fn missing_duplicate_mismatched_and_truncated_shards_are_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = ["render", "--size", "64x96", "--tile", "32x32"];
    for i in 1..=3 {
        let shard = format!("{i}/3");
        let out = format!("p{i}.sdfpart");
        let mut args = base.to_vec();
        args.extend(["--shard", &shard, "-o", &out]);
        run_ok(d, &args);
    }
    // Shard 2 of another render: another size.
    run_ok(
        d,
        &[
            "render",
            "--size",
            "64x97",
            "--tile",
            "32x32",
            "--shard",
            "2/3",
            "-o",
            "other.sdfpart",
        ],
    );
    let bytes = std::fs::read(d.join("p3.sdfpart")).unwrap();
    std::fs::write(d.join("cut.sdfpart"), &bytes[..bytes.len() - 41]).unwrap();
    // A part of format version 1 (before normals): refused by its version, not read wrongly.
    let mut old = std::fs::read(d.join("p2.sdfpart")).unwrap();
    old[7] = b'1';
    std::fs::write(d.join("old.sdfpart"), old).unwrap();
    let cases: [(&[&str], &[&str]); 6] = [
        (
            &["p1.sdfpart", "p3.sdfpart"],
            &["shard 2 of 3 missing", "hold shards 1, 3"],
        ),
        (
            &["p1.sdfpart", "p2.sdfpart", "p2.sdfpart", "p3.sdfpart"],
            &["shard 2/3 given twice", "p2.sdfpart"],
        ),
        (
            &["p1.sdfpart", "other.sdfpart", "p3.sdfpart"],
            &[
                "other.sdfpart",
                "p1.sdfpart",
                "image size",
                "64x97",
                "64x96",
            ],
        ),
        (
            &["p1.sdfpart", "p2.sdfpart", "cut.sdfpart"],
            &["cut.sdfpart", "truncated"],
        ),
        (
            &["p1.sdfpart", "old.sdfpart", "p3.sdfpart"],
            &[
                "old.sdfpart",
                "format version 1",
                "SDFMPRT1",
                "render the shard again",
            ],
        ),
        (
            &["p1.sdfpart", "scene.ron"],
            &["scene.ron", "not a partial frame file"],
        ),
    ];
    std::fs::write(d.join("scene.ron"), SPHERE).unwrap();
    for (parts, words) in cases {
        let mut args = vec!["merge"];
        args.extend_from_slice(parts);
        args.extend(["-o", "merged.png"]);
        let (code, err) = run_err(d, &args);
        assert_eq!(code, Some(2), "merge {parts:?}: exit {code:?}: {err}");
        for w in words {
            assert!(err.contains(w), "merge {parts:?}: '{w}' not in: {err}");
        }
        assert!(
            !d.join("merged.png").exists(),
            "merge {parts:?} left an image"
        );
    }
    // A shard the image has no tile rows for, and shards with what needs the whole frame.
    let (code, err) = run_err(d, &["render", "--size", "64x96", "--shard", "2/3"]);
    assert_eq!(code, Some(2), "{err}");
    assert!(
        err.contains("--shard 2/3") && err.contains("tile rows"),
        "{err}"
    );
    let (code, err) = run_err(
        d,
        &[
            "render", "--size", "64x96", "--shard", "1/1", "--aov", "depth",
        ],
    );
    assert_eq!(code, Some(2), "{err}");
    assert!(err.contains("--aov"), "{err}");
    let (code, err) = run_err(d, &["render", "--shard", "0/3"]);
    assert_eq!(code, Some(2), "{err}");
}

#[test]
fn exr_channels_hold_every_aov_and_png_has_the_srgb_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for (out, frame) in [("v.exr", "v.frame"), ("v.png", "w.frame")] {
        run_ok(
            d,
            &[
                "render", "--size", "67x45", "--tile", "16x16", "-o", out, "--frame", frame,
            ],
        );
    }
    let frame = read_frame_file(&d.join("v.frame")).unwrap();
    let img = exr::prelude::read_all_flat_layers_from_file(d.join("v.exr")).unwrap();
    let layer = &img.layer_data[0];
    assert_eq!(
        (layer.size.0, layer.size.1),
        (67, 45),
        "the EXR's data window"
    );
    let names: Vec<String> = layer
        .channel_data
        .list
        .iter()
        .map(|c| c.name.to_string())
        .collect();
    assert_eq!(
        names,
        [
            "A", "B", "G", "R", "depth", "material", "normal.X", "normal.Y", "normal.Z", "outcome",
            "steps"
        ]
    );
    use exr::prelude::FlatSamples;
    let n = frame.len();
    for ch in &layer.channel_data.list {
        let name = ch.name.to_string();
        let (want_f, want_u): (Vec<f32>, Vec<u32>) = match name.as_str() {
            "R" => (frame.color.iter().map(|c| c[0]).collect(), vec![]),
            "G" => (frame.color.iter().map(|c| c[1]).collect(), vec![]),
            "B" => (frame.color.iter().map(|c| c[2]).collect(), vec![]),
            "A" => (frame.color.iter().map(|c| c[3]).collect(), vec![]),
            "depth" => (frame.depth.clone(), vec![]),
            "normal.X" => (frame.normal.iter().map(|n| n[0]).collect(), vec![]),
            "normal.Y" => (frame.normal.iter().map(|n| n[1]).collect(), vec![]),
            "normal.Z" => (frame.normal.iter().map(|n| n[2]).collect(), vec![]),
            "steps" => (vec![], frame.steps.clone()),
            "material" => (vec![], frame.material.clone()),
            "outcome" => (vec![], frame.outcome.iter().map(|&o| o as u32).collect()),
            other => panic!("unexpected channel {other}"),
        };
        match &ch.sample_data {
            FlatSamples::F32(v) => {
                assert_eq!(v.len(), n, "{name}");
                let bad = v
                    .iter()
                    .zip(&want_f)
                    .position(|(a, b)| a.to_bits() != b.to_bits());
                assert_eq!(bad, None, "{name}: first pixel differing from the frame");
            }
            FlatSamples::U32(v) => {
                assert_eq!(v, &want_u, "{name}: differs from the frame");
            }
            FlatSamples::F16(_) => panic!("{name} is f16"),
        }
    }
    // The frame has misses and hits: the channels were not trivially equal.
    assert!(frame.material.contains(&sdfmarch::frame::NO_MATERIAL));
    assert!(frame.outcome.contains(&sdfmarch::frame::Outcome::Hit));
    check_seed_normals(&frame);

    // The PNG: the sRGB chunk, and the streamed file is the whole frame's file, byte for byte.
    let decoder = png::Decoder::new(std::io::BufReader::new(
        std::fs::File::open(d.join("v.png")).unwrap(),
    ));
    let reader = decoder.read_info().unwrap();
    assert!(
        reader.info().srgb.is_some(),
        "no sRGB chunk in the rendered PNG"
    );
    let frame = read_frame_file(&d.join("w.frame")).unwrap();
    write_image(&frame, 1.6, &d.join("whole.png")).unwrap();
    assert!(
        std::fs::read(d.join("whole.png")).unwrap() == std::fs::read(d.join("v.png")).unwrap(),
        "the streamed PNG differs from the PNG of the whole frame"
    );
}

/// The normals of a frame of the seed scene: unit length on hits, zeros elsewhere, `(0, 1, 0)` on
/// the floor away from the other surfaces, and along the radius on the red sphere (centre
/// (−1.6, 0.7, −0.4), radius 0.7) above its contact with the floor, within 1e-3 a component.
fn check_seed_normals(frame: &sdfmarch::frame::Frame) {
    use glam::DVec3;
    let scene = sdfmarch::scene::Scene::seed();
    let analysis = scene.analyse();
    let shader = sdfmarch::cpu::Shader::<f64>::new(&scene, &analysis, frame.width, frame.height);
    let (centre, radius) = (DVec3::new(-1.6, 0.7, -0.4), 0.7);
    let green = DVec3::new(1.5, 0.55, -0.9);
    let (mut floor, mut sphere) = (0, 0);
    for i in 0..frame.len() {
        let n = frame.normal[i];
        if !frame.is_hit(i) {
            assert_eq!(n, [0.0; 3], "pixel {i} missed: its normal is zero");
            continue;
        }
        let len = n.iter().map(|v| f64::from(*v).powi(2)).sum::<f64>().sqrt();
        assert!((len - 1.0).abs() < 1e-5, "pixel {i}: |n| = {len}");
        let (x, y) = (i as u32 % frame.width, i as u32 / frame.width);
        let d = shader.ray_dir(x, y);
        let p = scene.camera.eye + DVec3::new(d.x, d.y, d.z) * f64::from(frame.depth[i]);
        let n = DVec3::new(f64::from(n[0]), f64::from(n[1]), f64::from(n[2]));
        let clear = |c: DVec3, r: f64| (p - c).length() - r > 0.05;
        let column = p.x.hypot(p.z) < 0.8;
        let want = if p.y.abs() < 1e-3 && clear(centre, radius) && clear(green, 0.55) && !column {
            floor += 1;
            DVec3::Y
        } else if ((p - centre).length() - radius).abs() < 1e-3 && p.y > 0.1 {
            sphere += 1;
            (p - centre).normalize()
        } else {
            continue;
        };
        let off = (n - want).abs().max_element();
        assert!(
            off < 1e-3,
            "pixel ({x}, {y}) at {p}: normal {n}, expected {want}"
        );
    }
    eprintln!("normals checked on {floor} floor and {sphere} red-sphere pixels");
    assert!(
        floor > 100 && sphere > 20,
        "{floor} floor and {sphere} sphere pixels checked"
    );
}

#[test]
fn a_scene_of_50000_primitives_renders_within_a_bounded_resident_set() {
    // 50 000 spheres at 64x48: the scene, its plan and its scene data (BVH, cell lists) and
    // the driver. Cell-list entries that copied their items' data (16 B each, against 4), the
    // scene checked as one JSON value and the data held twice over took 425 MiB; now ~240 MiB.
    const BOUND_KIB: u64 = 320 * 1024;
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("grid.ron"), common::sphere_grid(50_000)).unwrap();
    let mut cmd = sdfmarch();
    cmd.current_dir(dir.path()).args([
        "render",
        "grid.ron",
        "--no-cache",
        "--size",
        "64x48",
        "-o",
        "grid.png",
    ]);
    let (kib, status) = peak_rss_kib(cmd);
    assert!(status.success(), "render grid.ron: {status}");
    assert!(kib > 0, "no VmHWM read for the child");
    assert!(
        kib <= BOUND_KIB,
        "50 000 spheres at 64x48: peak RSS {} MiB > {} MiB",
        kib / 1024,
        BOUND_KIB / 1024
    );
    let img = image::open(dir.path().join("grid.png")).unwrap();
    assert_eq!((img.width(), img.height()), (64, 48));
}
