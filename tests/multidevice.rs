//! Multi-device renders (`render --device all`, `--device 0,2`; docs/scale.md): the tiles of one
//! image shared among several Vulkan devices give, on devices of one driver, the frame of a
//! single-device render bit for bit; devices of different drivers are refused without
//! `--allow-mixed`, and with it each tile is the pixels of the device the report says rendered
//! it. Two devices of one driver are the system lavapipe's manifest listed twice
//! (`VK_DRIVER_FILES`: the loader opens an instance of the driver per manifest), or two contexts
//! on one device in the library; two drivers are the system lavapipe and the second Mesa (or
//! SwiftShader) of `scripts/install-drivers.sh` (`tests/common/drivers.rs`), skipped with a note
//! when neither is installed, unless the drivers are required (CI, `SDFMARCH_REQUIRE_DRIVERS=1`).

use std::path::{Path, PathBuf};
use std::process::Output;

use ash::vk;
use sdfmarch::frame::Frame;
use sdfmarch::frame::codec::{read_frame_file, read_frame_file_with_meta};
use sdfmarch::frame::stream::{Assembler, Collect};
use sdfmarch::gpu::FaultInjection;
use sdfmarch::render::{RenderError, VulkanRenderer, VulkanSettings, render_multi};
use sdfmarch::scene::Scene;
use serde_json::Value;

mod common;
use common::drivers::{installed_drivers, required};
use common::output_text as text;

const LVP_ICD: &str = "/usr/share/vulkan/icd.d/lvp_icd.x86_64.json";

/// 96×64 in 16×16 tiles: 24 tiles, enough for both devices.
const SIZE: (u32, u32) = (96, 64);
const TILES: usize = 24;

fn settings() -> VulkanSettings {
    VulkanSettings {
        tile: [16, 16],
        ..VulkanSettings::default()
    }
}

/// Rows `rows` of the seed scene shared among `renderers`, as a frame of those rows.
fn multi_frame(
    renderers: &[&VulkanRenderer],
    rows: std::ops::Range<u32>,
) -> Result<(Frame, sdfmarch::render::MultiRendered), RenderError> {
    let mut collect = Collect::new(SIZE.0, rows.end - rows.start);
    let mut shifted = Shift(rows.start, &mut collect);
    let mut assembler = Assembler::new(SIZE.0, rows.clone(), &mut shifted);
    let r = render_multi(
        renderers,
        &Scene::seed(),
        SIZE,
        rows,
        &settings(),
        &mut assembler,
        &mut |_, _| {},
    )?;
    assembler.finish().unwrap();
    Ok((collect.into_frame(), r))
}

/// Bands of rows from `.0` on into a frame whose row 0 is row `.0`.
struct Shift<'a>(u32, &'a mut Collect);

impl sdfmarch::frame::stream::BandSink for Shift<'_> {
    fn band(&mut self, y: u32, band: &Frame) -> sdfmarch::frame::output::Result<()> {
        self.1.band(y - self.0, band)
    }
}

/// Rows `rows` of a frame.
fn rows_of(f: &Frame, rows: std::ops::Range<u32>) -> Frame {
    let mut out = Frame::new(f.width, rows.end - rows.start);
    let (a, b) = (
        f.index(0, rows.start),
        f.index(0, rows.end - 1) + f.width as usize,
    );
    out.color.copy_from_slice(&f.color[a..b]);
    out.depth.copy_from_slice(&f.depth[a..b]);
    out.steps.copy_from_slice(&f.steps[a..b]);
    out.material.copy_from_slice(&f.material[a..b]);
    out.outcome.copy_from_slice(&f.outcome[a..b]);
    out.normal.copy_from_slice(&f.normal[a..b]);
    out
}

/// Every tile rendered by exactly one device, and each device at least one.
fn assert_shared(tiles: &[Vec<usize>], total: usize) {
    let mut all: Vec<usize> = tiles.iter().flatten().copied().collect();
    all.sort_unstable();
    assert_eq!(all, (0..total).collect::<Vec<_>>(), "tiles {tiles:?}");
    assert!(
        tiles.iter().all(|t| !t.is_empty()),
        "a device got no tile: {tiles:?}"
    );
}

#[test]
fn contexts_on_one_device_share_a_render_bit_for_bit() {
    let (a, b) = (common::renderer(), common::renderer());
    let single = a
        .render(&Scene::seed(), SIZE.0, SIZE.1, &settings(), &mut |_, _| {})
        .unwrap()
        .frame;
    let (frame, r) = multi_frame(&[&a, &b], 0..SIZE.1).unwrap();
    assert!(
        frame == single,
        "the shared render differs from the single one"
    );
    assert_eq!((r.tiles, r.tile), (TILES, [16, 16]));
    let tiles: Vec<Vec<usize>> = r.shares.iter().map(|s| s.tiles.clone()).collect();
    assert_shared(&tiles, TILES);
    assert_eq!(r.shares.iter().map(|s| s.pixels).sum::<u64>(), 96 * 64);
    // Rows of the image only (a shard): the same rows of the single frame.
    let (part, r) = multi_frame(&[&a, &b], 24..60).unwrap();
    assert!(part == rows_of(&single, 24..60), "rows 24..60 differ");
    assert_eq!(r.tiles, 6 * 3);
    for r in [&a, &b] {
        let problems = r.context().validation_log().problems();
        assert!(problems.is_empty(), "validation: {problems:?}");
    }
}

#[test]
fn a_failing_device_stops_the_render_and_is_named() {
    let (a, b) = (common::renderer(), common::renderer());
    let scene = Scene::seed();
    // Pipelines first: the fault then hits b's first tile, not its warm-up.
    for r in [&a, &b] {
        r.prepare(&scene, &settings()).unwrap();
    }
    b.context().inject_fault(FaultInjection {
        batch: 0,
        result: vk::Result::ERROR_DEVICE_LOST,
    });
    let err = multi_frame(&[&a, &b], 0..SIZE.1).unwrap_err();
    assert!(
        matches!(err, RenderError::OnDevice { position: 1, .. }),
        "{err:?}"
    );
    let msg = err.to_string();
    assert!(msg.starts_with("device 1 of the render, [0] "), "{msg}");
    assert!(msg.contains("device lost during tile (x="), "{msg}");
    // Both render again afterwards.
    multi_frame(&[&a, &b], 0..SIZE.1).unwrap();
}

/// Runs `sdfmarch args` in `dir` on the drivers of `manifests` only (validation on).
fn sdfmarch(dir: &Path, manifests: &[PathBuf], args: &[&str]) -> Output {
    let files = std::env::join_paths(manifests).unwrap();
    let cache = dir.join(".cache");
    common::run_sdfmarch(
        dir,
        args,
        &[
            ("VK_DRIVER_FILES", files.as_os_str()),
            ("VK_ICD_FILENAMES", files.as_os_str()),
            ("SDFMARCH_VALIDATION", "1".as_ref()),
            ("SDFMARCH_CACHE_DIR", cache.as_os_str()),
        ],
    )
}

fn ok(o: Output, what: &str) -> String {
    assert!(o.status.success(), "{what}: {}", text(&o));
    text(&o)
}

/// The system lavapipe's manifest, and a copy of it beside (a second instance of the driver).
fn lavapipe_twice(dir: &Path) -> Vec<PathBuf> {
    assert!(
        Path::new(LVP_ICD).is_file(),
        "{LVP_ICD} is missing: install mesa-vulkan-drivers"
    );
    let copy = dir.join("lvp_icd.copy.json");
    std::fs::copy(LVP_ICD, &copy).unwrap();
    vec![LVP_ICD.into(), copy]
}

const RENDER: &[&str] = &["render", "--size", "96x64", "--tile", "16x16"];

fn render_args<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    RENDER
        .iter()
        .copied()
        .chain(extra.iter().copied())
        .collect()
}

fn json(dir: &Path, file: &str) -> Value {
    let text = std::fs::read_to_string(dir.join(file)).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/schema/render.schema.json");
    let schema: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let validator = jsonschema::validator_for(&schema).unwrap();
    let errors: Vec<String> = validator.iter_errors(&v).map(|e| e.to_string()).collect();
    assert!(errors.is_empty(), "{file}: {errors:?}");
    v
}

/// Each device's sorted tile indices in a report.
fn shares(v: &Value) -> Vec<Vec<usize>> {
    v["devices"]
        .as_array()
        .expect("a devices list")
        .iter()
        .map(|d| {
            let t: Vec<usize> = d["tile_indices"]
                .as_array()
                .unwrap()
                .iter()
                .map(|i| i.as_u64().unwrap() as usize)
                .collect();
            assert_eq!(d["tiles"].as_u64(), Some(t.len() as u64));
            t
        })
        .collect()
}

#[test]
fn two_instances_of_lavapipe_render_the_single_frame() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let icds = lavapipe_twice(d);
    let all = ok(
        sdfmarch(
            d,
            &icds,
            &render_args(&[
                "--device",
                "all",
                "-o",
                "all.png",
                "--frame",
                "all.frame",
                "--json",
                "all.json",
            ]),
        ),
        "--device all",
    );
    assert!(
        all.contains("device 0 [0] llvmpipe") && all.contains("device 1 [1] llvmpipe"),
        "{all}"
    );
    assert!(all.contains("on 2 devices"), "{all}");
    assert!(!all.contains("; tiles "), "one driver: no tile list: {all}");
    // Each device's validation line names it.
    for i in 0..2 {
        let line = format!("validation on device {i} [{i}] llvmpipe");
        assert!(all.contains(&line), "{line}: {all}");
    }
    // One tile for two devices: the idle one says why.
    let one = ok(
        sdfmarch(
            d,
            &icds,
            &[
                "render", "--size", "16x16", "--tile", "16x16", "--device", "all", "-o", "one.png",
            ],
        ),
        "--device all, one tile",
    );
    assert!(
        one.contains("0 of 1 tiles") && one.contains("idle: the image has fewer tiles"),
        "{one}"
    );
    ok(
        sdfmarch(
            d,
            &icds,
            &render_args(&["--device", "1", "-o", "one.png", "--frame", "one.frame"]),
        ),
        "--device 1",
    );
    let (a, b) = (
        read_frame_file(&d.join("all.frame")).unwrap(),
        read_frame_file(&d.join("one.frame")).unwrap(),
    );
    assert!(a == b, "--device all differs from --device 1");
    assert_eq!(
        std::fs::read(d.join("all.png")).unwrap(),
        std::fs::read(d.join("one.png")).unwrap()
    );
    let v = json(d, "all.json");
    assert_shared(&shares(&v), TILES);
    assert_eq!(v["tiles"], TILES);
}

/// The second drivers: the second Mesa and SwiftShader, those installed; none (with a note)
/// when neither is installed and the drivers are not required.
fn second_drivers() -> Vec<PathBuf> {
    let drivers = installed_drivers().unwrap_or_else(|e| panic!("{e}"));
    let found: Vec<PathBuf> = ["mesa-backports", "swiftshader"]
        .iter()
        .filter_map(|n| drivers.iter().find(|d| d.name == *n))
        .map(|d| d.manifest.clone())
        .collect();
    match found {
        f if !f.is_empty() => f,
        _ if required() => panic!(
            "no second driver (mesa-backports or swiftshader) for the multi-device tests: run \
             scripts/install-drivers.sh"
        ),
        _ => {
            eprintln!(
                "note: skipped: no second Vulkan driver (run scripts/install-drivers.sh to test \
                 a render shared between two drivers)"
            );
            Vec::new()
        }
    }
}

/// The index `devices --json` gives the device of a report's `device` object.
fn index_of(devices: &Value, device: &Value) -> usize {
    let same = |d: &&Value| {
        ["name", "driver_info", "device_uuid"]
            .iter()
            .all(|k| d[k] == device[k])
    };
    let d = devices["devices"]
        .as_array()
        .unwrap()
        .iter()
        .find(same)
        .expect("the device is listed");
    d["index"].as_u64().unwrap() as usize
}

#[test]
fn devices_of_two_drivers_need_allow_mixed_and_each_tile_is_its_devices() {
    for other in second_drivers() {
        mixed_render(other);
    }
}

/// The system lavapipe and `other`: refused without `--allow-mixed`; with it, each tile is the
/// pixels of its device's own render.
fn mixed_render(other: PathBuf) {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let icds = vec![PathBuf::from(LVP_ICD), other];
    let refused = sdfmarch(d, &icds, &render_args(&["--device", "0,1", "-o", "x.png"]));
    assert!(!refused.status.success(), "{}", text(&refused));
    let msg = text(&refused);
    assert!(
        msg.contains("--device 0,1: the devices run different drivers")
            && msg.contains("--allow-mixed"),
        "{msg}"
    );
    assert!(!d.join("x.png").exists());
    let mixed = ok(
        sdfmarch(
            d,
            &icds,
            &render_args(&[
                "--device",
                "all",
                "--allow-mixed",
                "-o",
                "m.png",
                "--frame",
                "m.frame",
                "--json",
                "m.json",
            ]),
        ),
        "--allow-mixed",
    );
    assert!(
        mixed.contains("; tiles "),
        "the summary lists each device's tiles: {mixed}"
    );
    let v = json(d, "m.json");
    let tiles = shares(&v);
    assert_shared(&tiles, TILES);
    let devices: Value =
        serde_json::from_str(&ok(sdfmarch(d, &icds, &["devices", "--json"]), "devices")).unwrap();
    let (m, meta) = read_frame_file_with_meta(&d.join("m.frame")).unwrap();
    // The frame says it is a mosaic (merge and compare do not take it for one device's).
    let meta = meta.expect("the frame's metadata");
    assert!(meta.device.starts_with("mosaic of 2 devices: "), "{meta:?}");
    for (k, share) in v["devices"].as_array().unwrap().iter().enumerate() {
        let i = index_of(&devices, &share["device"]).to_string();
        let file = format!("d{i}.frame");
        ok(
            sdfmarch(
                d,
                &icds,
                &render_args(&["--device", &i, "-o", "d.png", "--frame", &file]),
            ),
            "single",
        );
        let single = read_frame_file(&d.join(&file)).unwrap();
        for &t in &tiles[k] {
            let (x0, y0) = ((t % 6) as u32 * 16, (t / 6) as u32 * 16);
            for (x, y) in (y0..y0 + 16).flat_map(|y| (x0..x0 + 16).map(move |x| (x, y))) {
                let p = m.index(x, y);
                let same = m.color[p].map(f32::to_bits) == single.color[p].map(f32::to_bits)
                    && m.depth[p].to_bits() == single.depth[p].to_bits()
                    && (m.steps[p], m.material[p], m.outcome[p])
                        == (single.steps[p], single.material[p], single.outcome[p]);
                assert!(same, "pixel ({x}, {y}) of tile {t} is not device {i}'s");
            }
        }
    }
}

#[test]
fn device_lists_are_checked_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let one = vec![PathBuf::from(LVP_ICD)];
    let cases: [(&[&str], &str); 4] = [
        (
            &["--device", "0,7"],
            "--device 0,7: there is no device 7; the devices are: [0] llvmpipe",
        ),
        (&["--device", "0,0"], "device 0 is given twice"),
        (
            &["--allow-mixed"],
            "--allow-mixed applies to a render on several devices",
        ),
        (
            &["--device", "all", "--backend", "cpu"],
            "--device, --tile only apply to --backend vulkan",
        ),
    ];
    for (extra, needle) in cases {
        let o = sdfmarch(d, &one, &render_args(&[extra, &["-o", "x.png"]].concat()));
        assert!(!o.status.success(), "{extra:?}: {}", text(&o));
        assert!(text(&o).contains(needle), "{extra:?}: {}", text(&o));
        assert!(!d.join("x.png").exists(), "{extra:?} wrote an image");
    }
    let alone = ok(
        sdfmarch(d, &one, &render_args(&["--device", "all", "-o", "x.png"])),
        "alone",
    );
    assert!(
        alone.contains("note: --device all: one device only, [0] llvmpipe"),
        "{alone}"
    );
    assert!(
        alone.contains("device 0 [0] llvmpipe") && alone.contains("24 of 24 tiles"),
        "{alone}"
    );
}
