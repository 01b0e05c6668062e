//! What a driver's loop limiter must not do: draw a wrong picture. On lavapipe (Mesa 22.3.6)
//! gallivm ends every loop of a SIMD vector of 8 invocations once all of its loops together
//! have run 65535 iterations (`src/gpu/loop_limit.rs`). Regressions (issue 14):
//! - a workgroup whose width is not a multiple of 8 ran the spare lanes of its last vector with
//!   loads that read nothing, their group walks never ended and spent the limit, so scenes with
//!   a group of ≥ 64 primitives lost their hits (64 spheres at 32×24: 12 hits with 4×4 against
//!   132; 2025 at 64×48: 32 against 608);
//! - a ray that needs more iterations than the limit came back "out of steps", a picture the CPU
//!   reference does not draw; it is now marked not computed, loudly.

use sdfmarch::Precision;
use sdfmarch::frame::diff::diff;
use sdfmarch::frame::{Frame, Outcome};
use sdfmarch::render::{VulkanRenderer, VulkanSettings};
use sdfmarch::report::bench::scaled_scene;
use sdfmarch::scene::Scene;
use sdfmarch::scene::builder::cylinder;

mod common;

/// llvmpipe's limit (`LP_MAX_TGSI_LOOP_ITERATIONS`, Mesa 22.3.6).
const LLVMPIPE_LIMIT: u32 = 65535;

/// A ray down the axis of a hollow tube of radius 0.025 (an onion of a thin cylinder along z),
/// `length` long, to its far cap: every step is at most 0.025, so the march takes about
/// `length / 0.025` steps (80 600 for a length of 2000). Tiny epsilons keep the wall from
/// counting as a hit along the way.
fn tube(length: f64) -> Scene {
    let half = length / 2.0;
    let root = cylinder(0.03, half)
        .onion(0.005)
        .rotate([1.0, 0.0, 0.0], 90.0);
    let mut s = Scene::new(root).with_camera([0.0, 0.0, 10.0 - half], [0.0, 0.0, 0.0], 0.0001);
    s.settings.max_steps = 200_000;
    s.settings.hit_epsilon = 1e-7;
    s.settings.hit_epsilon_floor = 1e-6;
    s.settings.far = 2.0 * length;
    s.settings.ao = None;
    s
}

fn render(r: &VulkanRenderer, scene: &Scene, w: u32, h: u32, workgroup: [u32; 2]) -> Frame {
    let settings = VulkanSettings {
        workgroup,
        ..VulkanSettings::default()
    };
    r.render(scene, w, h, &settings, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("workgroup {workgroup:?}: {e}"))
        .frame
}

fn is_llvmpipe_22(r: &VulkanRenderer) -> bool {
    let info = r.context().info();
    info.driver_name == "llvmpipe" && info.driver_info.starts_with("Mesa 22.")
}

#[test]
fn the_probe_measures_the_drivers_loop_limit() {
    let r = common::renderer();
    let limit = r.context().loop_limit().unwrap();
    let info = r.context().info();
    if is_llvmpipe_22(&r) {
        assert_eq!(
            limit,
            Some(LLVMPIPE_LIMIT),
            "{} ({}): the probe measured {limit:?}",
            info.name,
            info.driver_info
        );
    }
    eprintln!("{} ({}): loop limit {limit:?}", info.name, info.driver_info);
    // Measured once per context.
    assert_eq!(r.context().loop_limit().unwrap(), limit);
}

/// Every pixel is either what the CPU reference drew (hit or miss alike) or marked not
/// computed, with a zero normal; never anything else.
fn assert_computed_or_marked(name: &str, gpu: &Frame, cpu: &Frame) {
    for i in 0..gpu.len() {
        let (g, c) = (gpu.outcome[i], cpu.outcome[i]);
        assert!(
            g == Outcome::LoopLimit || g == c,
            "{name}: pixel {i} is {g:?} on the device but {c:?} on the CPU reference"
        );
        if g == Outcome::LoopLimit {
            assert_eq!(gpu.normal[i], [0.0; 3], "{name}: pixel {i} not computed");
        }
    }
}

#[test]
fn a_march_beyond_the_loop_limit_is_marked_not_computed() {
    let r = common::renderer();
    let limit = r.context().loop_limit().unwrap();
    let long = tube(2000.0);
    let cpu = sdfmarch::cpu::render(&long, 4, 4, Precision::F32, &|_| {});
    assert!(
        (0..cpu.len()).all(|i| cpu.is_hit(i) && cpu.steps[i] > LLVMPIPE_LIMIT),
        "the CPU reference hits the far cap after more than {LLVMPIPE_LIMIT} steps: steps {:?}",
        cpu.steps
    );
    let gpu = render(&r, &long, 4, 4, [8, 8]);
    assert_computed_or_marked("2000-long tube", &gpu, &cpu);
    if limit.is_some() {
        assert_eq!(
            gpu.loop_limited(),
            16,
            "every ray needs more than the limit {limit:?}: {:?}",
            gpu.outcome
        );
        let e = r
            .loop_limit_error(&gpu)
            .expect("an error for the marked pixels");
        let msg = e.to_string();
        let name = &r.context().info().name;
        assert!(
            msg.contains("16 of 16 pixels") && msg.contains(name.as_str()),
            "the error names the pixels and the device: {msg}"
        );
        if is_llvmpipe_22(&r) {
            assert!(msg.contains("65535"), "the error names the limit: {msg}");
        }
    } else {
        assert_eq!(gpu.loop_limited(), 0, "no limit, nothing marked");
    }
    // A march well below the limit is drawn, as on the CPU (no false alarm).
    let short = tube(200.0);
    let cpu = sdfmarch::cpu::render(&short, 4, 4, Precision::F32, &|_| {});
    let gpu = render(&r, &short, 4, 4, [8, 8]);
    assert!(cpu.steps.iter().all(|&s| s > 7000), "{:?}", cpu.steps);
    assert_eq!(gpu.loop_limited(), 0, "{:?}", gpu.outcome);
    assert_computed_or_marked("200-long tube", &gpu, &cpu);
    assert!(r.loop_limit_error(&gpu).is_none());
    let report = sdfmarch::gpu::teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

/// Workgroup shapes whose width is not a multiple of llvmpipe's 8 lanes, and width 1 (where the
/// compiler folds the local x to 0 in every lane).
const ODD_WORKGROUPS: [[u32; 2]; 8] = [
    [4, 4],
    [12, 4],
    [6, 6],
    [9, 1],
    [3, 5],
    [1, 1],
    [1, 8],
    [2, 2],
];

#[test]
fn every_workgroup_shape_draws_the_image_of_8x8() {
    let r = common::renderer();
    for (n, (w, h)) in [(64, (32, 24)), (2025, (64, 48))] {
        let scene = scaled_scene(n).unwrap();
        let base = render(&r, &scene, w, h, [8, 8]);
        let cpu = sdfmarch::cpu::render(&scene, w, h, Precision::F32, &|_| {});
        let d = diff(&cpu, &base, 2e-4).unwrap();
        assert!(
            d.flips == 0 && d.interior_differ == 0 && base.loop_limited() == 0,
            "{n} spheres, 8×8 against the CPU reference: {}",
            d.summary()
        );
        for wg in ODD_WORKGROUPS {
            let f = render(&r, &scene, w, h, wg);
            let hits = |f: &Frame| (0..f.len()).filter(|&i| f.is_hit(i)).count();
            assert!(
                f == base,
                "{n} spheres at {w}×{h}: workgroup {wg:?} changed the image ({} hits against {}, \
                 {} not computed): {}",
                hits(&f),
                hits(&base),
                f.loop_limited(),
                diff(&base, &f, 0.0).unwrap().summary()
            );
        }
    }
    let report = sdfmarch::gpu::teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

/// Runs the `sdfmarch` binary in `dir` under the validation layer, its caches inside `dir`.
fn sdfmarch(dir: &std::path::Path, args: &[&str]) -> (bool, Option<i32>, String) {
    let cache = dir.join(".cache");
    let o = common::run_sdfmarch(
        dir,
        args,
        &[
            ("SDFMARCH_VALIDATION", "1".as_ref()),
            ("SDFMARCH_CACHE_DIR", cache.as_os_str()),
        ],
    );
    (o.status.success(), o.status.code(), common::output_text(&o))
}

fn write_scene(dir: &std::path::Path, name: &str, scene: &Scene) -> String {
    let path = dir.join(name);
    std::fs::write(&path, scene.to_ron()).unwrap();
    path.display().to_string()
}

/// On a driver with a loop limit (probed), `render`, `compare`, `profile` and `bench` each say
/// which pixels were not computed and fail (`bench` marks its runners), instead of drawing the
/// kernel's cut-short work as a picture; without one, they draw what the CPU reference draws.
#[test]
fn the_commands_say_what_the_driver_did_not_compute() {
    let limit = common::renderer().context().loop_limit().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let tube = write_scene(dir.path(), "tube.ron", &tube(2000.0));
    let (ok, code, out) = sdfmarch(
        dir.path(),
        &["render", &tube, "--size", "4x4", "-o", "t.png"],
    );
    assert!(
        dir.path().join("t.png").is_file(),
        "the image is written: {out}"
    );
    let Some(limit) = limit else {
        assert!(
            ok && out.contains("(16 hit, 0 missed, 0 out of steps)"),
            "{out}"
        );
        return;
    };
    assert!(
        !ok && code == Some(2),
        "render must fail as an error (exit 2): {out}"
    );
    assert!(
        out.contains("16 NOT COMPUTED (driver loop limit)")
            && out.contains("16 of 16 pixels were not computed on '")
            && out.contains(&format!("after {limit} iterations")),
        "render says which pixels, the device and the limit: {out}"
    );
    let (ok, code, out) = sdfmarch(
        dir.path(),
        &[
            "compare", &tube, "--side", "vulkan", "--side", "cpu", "--size", "4x4",
        ],
    );
    assert!(
        !ok && code == Some(1) && out.contains("side 1 'vulkan' did not compute 16 pixels"),
        "compare fails the pair: {out}"
    );
    let (ok, code, out) = sdfmarch(
        dir.path(),
        &[
            "profile",
            &tube,
            "--size",
            "4x4",
            "--workgroups",
            "8x8",
            "--tiles",
            "4x4",
            "--warmup",
            "0",
            "--repeats",
            "1",
            "-o",
            "p",
        ],
    );
    assert!(
        !ok && code == Some(1) && out.contains("NOT COMPUTED: 16 pixels (driver loop limit)"),
        "profile flags the configuration and fails its check (exit 1): {out}"
    );
    // The bench's hand-written 4096-sphere kernel walks a BVH (it draws every pixel); its loop
    // over every sphere spends llvmpipe's 65535 iterations in 16 steps, and a runner the
    // driver cut short is marked in the bench's table, its time called that of a cut-short
    // render.
    let (loop_source, data) = sdfmarch::report::bench::baseline_spheres_with(4096, false).unwrap();
    let r = common::renderer();
    let out = sdfmarch::report::bench::render_source_once(
        r.context(),
        "baseline",
        &loop_source,
        &data,
        16,
        12,
        [8, 8],
    )
    .unwrap();
    let cut = out
        .render
        .to_frame()
        .outcome
        .iter()
        .filter(|&&o| o == Outcome::LoopLimit)
        .count();
    assert!(cut > 0, "the loop over 4096 spheres is cut short");
    let spec = sdfmarch::report::bench::BenchSpec {
        seed_size: None,
        scaled_size: (8, 6),
        primitives: vec![4096],
        repeats: 1,
        compile_runs: 1,
        cpu: false,
        ..Default::default()
    };
    let cache = tempfile::tempdir().unwrap();
    let process = sdfmarch::report::bench::RenderProcess::new(env!("CARGO_BIN_EXE_sdfmarch"));
    let at = (&process, cache.path());
    let mut report = sdfmarch::report::bench::run(&spec, at, &mut |_| {}).unwrap();
    let hand = report.cases[0].runs.iter_mut();
    let hand = hand.filter(|m| m.runner == sdfmarch::report::bench::Runner::HandWritten);
    let hand = hand.last().expect("a hand-written runner");
    assert_eq!(hand.not_computed, 0, "the BVH kernel draws every pixel");
    hand.not_computed = cut;
    let text = report.table();
    assert!(
        text.contains(&format!("NOT COMPUTED: {cut} pixels (driver loop limit)"))
            && text.contains("did not compute every pixel"),
        "bench marks the runner: {text}"
    );
}

/// A workgroup that is not a multiple of the SIMD width draws the 8×8 image, and the commands
/// say that it leaves lanes idle.
#[test]
fn the_commands_draw_odd_workgroups_right_and_say_so() {
    let dir = tempfile::tempdir().unwrap();
    let group = write_scene(dir.path(), "group.ron", &scaled_scene(64).unwrap());
    let is_llvmpipe = common::renderer().context().info().driver_name == "llvmpipe";
    let note = |out: &str, wg: &str| !is_llvmpipe || out.contains(&format!("workgroup{wg}"));
    let (ok, _, out) = sdfmarch(
        dir.path(),
        &[
            "render",
            &group,
            "--size",
            "32x24",
            "--workgroup",
            "4x4",
            "-o",
            "g.png",
        ],
    );
    assert!(
        ok && out.contains("(132 hit, 636 missed, 0 out of steps)"),
        "{out}"
    );
    assert!(note(&out, " 4x4 leaves SIMD lanes idle"), "{out}");
    let (ok, _, out) = sdfmarch(
        dir.path(),
        &[
            "profile",
            &group,
            "--size",
            "32x24",
            "--workgroups",
            "8x8,4x4,1x1",
            "--tiles",
            "32x24",
            "--warmup",
            "0",
            "--repeats",
            "1",
            "-o",
            "p",
        ],
    );
    assert!(
        ok && out.contains("bit-identical to the default's") && !out.contains("IMAGE DIFFERS"),
        "{out}"
    );
    assert!(note(&out, "s 4x4, 1x1 leave SIMD lanes idle"), "{out}");
    let (ok, _, out) = sdfmarch(
        dir.path(),
        &[
            "compare",
            &group,
            "--side",
            "vulkan",
            "--side",
            "cpu",
            "--size",
            "32x24",
            "--workgroup",
            "9x1",
            "--max-interior-pixels",
            "0",
        ],
    );
    assert!(ok && out.contains("PASS"), "{out}");
    assert!(note(&out, " 9x1 leaves SIMD lanes idle"), "{out}");
}

#[test]
fn the_workgroup_note_names_the_shapes_that_leave_lanes_idle() {
    use sdfmarch::render::workgroup_note;
    // llvmpipe fills its 8 lanes along each workgroup row.
    for wg in [[4, 4], [12, 4], [6, 6], [9, 1], [1, 1], [1, 8]] {
        let note = workgroup_note("cpu", 8, wg).unwrap_or_default();
        let name = format!("workgroup {}x{} leaves SIMD lanes idle", wg[0], wg[1]);
        assert!(note.contains(&name), "{wg:?}: {note}");
    }
    for wg in [[8, 8], [16, 1], [8, 3], [1024, 1]] {
        assert_eq!(workgroup_note("cpu", 8, wg), None, "{wg:?}");
    }
    // A GPU's subgroups take the workgroup's invocations in order: 8×4 fills 32 lanes.
    assert_eq!(workgroup_note("discrete-gpu", 32, [8, 4]), None);
    assert!(workgroup_note("discrete-gpu", 32, [4, 4]).is_some());
    // An unknown subgroup size says nothing.
    assert_eq!(workgroup_note("cpu", 0, [3, 3]), None);
}
