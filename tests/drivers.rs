//! The GPU-against-reference suite stamped out once per installed Vulkan driver (fidget-style:
//! one suite, one instance per backend). `scripts/install-drivers.sh` puts SwiftShader and a
//! second Mesa beside the system's lavapipe (`tests/common/drivers.rs` finds them); every other
//! test binary runs on the system driver, this one runs its suite on each extra driver, each in a
//! child process of this binary whose loader sees only that driver (`VK_DRIVER_FILES`), the
//! drivers in parallel. The children run under the validation layer when the suite does
//! (`SDFMARCH_VALIDATION=1`) and append to the same validation log.
//!
//! Each driver's bounds come from its measured builtin precision: this binary first probes the
//! system driver (`sdfmarch probe`'s measurements), each child probes its own, and
//! [`common::bounds::derived_f32`] scales the f32 bounds by how much less precise the builtins
//! a scene's kernel uses are. With the kernel's software sin/cos/pow (which every conformant
//! driver computes alike) a driver must meet the system driver's own f32 bounds. f64 cases run
//! where the device has shaderFloat64 and say so where it has not.
//!
//! A harness-less test (`harness = false` in Cargo.toml): `cargo test --test drivers [FILTER]`
//! runs the drivers whose name contains FILTER; the children are `drivers --driver-child NAME`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use sdfmarch::Precision;
use sdfmarch::frame::Frame;
use sdfmarch::render::{SoftBuiltins, VulkanRenderer, VulkanSettings};
use sdfmarch::report::bench::scaled_scene;
use sdfmarch::report::probe::{self, ProbeReport, Source};
use sdfmarch::scene::Scene;

mod backend_suite;
mod common;
mod oracle_support;
use common::bounds::{self, Bounds, F32, F64, Sensitivity, within};
use common::drivers::{Driver, installed_drivers};

/// A scene the suite renders against the CPU, with its name and size.
struct SuiteScene {
    name: String,
    scene: Scene,
    size: (u32, u32),
}

/// The scenes of the f32 cases: every example scene at 64×48, every primitive, operator and
/// warp alone at 40×30, twelve random scenes at 41×29. Named `group/name`.
fn suite_scenes() -> Vec<SuiteScene> {
    let mut out = Vec::new();
    for (name, scene) in common::example_scenes() {
        out.push(SuiteScene {
            name: format!("example/{name}"),
            scene,
            size: (64, 48),
        });
    }
    for (name, scene) in sdfmarch::testing::catalog::single_feature_scenes() {
        out.push(SuiteScene {
            name: format!("feature/{name}"),
            scene,
            size: (40, 30),
        });
    }
    for seed in 0..12 {
        out.push(SuiteScene {
            name: format!("random/{seed}"),
            scene: sdfmarch::testing::random::random_scene(seed, 4),
            size: (41, 29),
        });
    }
    out
}

/// The flag that makes this binary run one driver's suite.
const CHILD_FLAG: &str = "--driver-child";
/// Where the parent leaves what it measured on the system driver for the children.
const REFERENCE_ENV: &str = "SDFMARCH_DRIVERS_REFERENCE";

/// What the parent measured on the system driver: its probe and how much its builtins move
/// each suite scene.
#[derive(serde::Serialize, serde::Deserialize)]
struct Reference {
    probe: ProbeReport,
    sensitivity: BTreeMap<String, Sensitivity>,
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == CHILD_FLAG) {
        let name = args.get(i + 1).cloned().unwrap_or_default();
        std::process::exit(child(&name));
    }
    if args.iter().any(|a| a == "--list") {
        for d in installed_drivers().unwrap_or_default() {
            println!("drivers::{}: test", d.name);
        }
        return;
    }
    let filters: Vec<&String> = args.iter().filter(|a| !a.starts_with('-')).collect();
    std::process::exit(parent(&filters));
}

/// Probes the system driver, runs every selected driver's suite in a child, reports.
fn parent(filters: &[&String]) -> i32 {
    let drivers = match installed_drivers() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("error: {e}");
            return 1;
        }
    };
    let drivers: Vec<Driver> = drivers
        .into_iter()
        .filter(|d| {
            let id = format!("drivers::{}", d.name);
            filters.is_empty() || filters.iter().any(|f| id.contains(f.as_str()))
        })
        .collect();
    if drivers.is_empty() {
        println!("running 0 driver suites");
        return 0;
    }
    let reference = match probe_system_driver() {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: probing the system driver: {e}");
            return 1;
        }
    };
    println!("running {} driver suites in parallel", drivers.len());
    let start = Instant::now();
    let results: Vec<(String, bool, String)> = std::thread::scope(|s| {
        let handles: Vec<_> = drivers
            .iter()
            .map(|d| s.spawn(|| run_child(d, &reference)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a child runner panicked"))
            .collect()
    });
    let mut failed = 0;
    for (name, ok, output) in &results {
        println!("---- drivers::{name} ----\n{output}");
        if !ok {
            failed += 1;
        }
    }
    println!(
        "driver suites: {} passed, {failed} failed in {:.1} s",
        results.len() - failed,
        start.elapsed().as_secs_f64()
    );
    i32::from(failed > 0)
}

/// Probes the system driver and measures how much its builtins move each suite scene (its
/// render with its builtins against its render with the software ones); saves both for the
/// children and returns the file.
fn probe_system_driver() -> Result<PathBuf, String> {
    let r = common::renderer();
    let probe = probe::probe(r.context(), &mut |_| {}).map_err(|e| e.to_string())?;
    let mut sensitivity = BTreeMap::new();
    for s in suite_scenes() {
        let render = |soft| {
            let settings = VulkanSettings {
                soft_builtins: soft,
                ..f32_settings()
            };
            r.render(&s.scene, s.size.0, s.size.1, &settings, &mut |_, _| {})
                .map(|x| x.frame)
                .map_err(|e| format!("{}: {e}", s.name))
        };
        let (own, soft) = (render(SoftBuiltins::NONE)?, render(SoftBuiltins::ALL)?);
        let d = sdfmarch::frame::diff::diff(&soft, &own, 0.0).map_err(|e| e.to_string())?;
        sensitivity.insert(
            s.name,
            Sensitivity {
                interior: d.max_abs_interior,
                flips: d.flips,
            },
        );
    }
    let clean = sdfmarch::render::teardown(r.into_context());
    if !clean.is_clean() {
        return Err(format!("teardown: {clean}"));
    }
    let dir = common::output_dir().join("drivers");
    std::fs::create_dir_all(&dir).map_err(|e| e.to_string())?;
    let path = dir.join(format!("reference-{}.json", std::process::id()));
    println!(
        "reference: {} ({}): sin/cos within {:.2e}, pow within {:.2e}; its builtins move the \
         suite scenes by at most {:.2e}",
        probe.device.device.name,
        probe.device.device.driver_info,
        probe.max_abs("sin").unwrap_or(0.0),
        probe.max_abs("pow").unwrap_or(0.0),
        sensitivity.values().map(|s| s.interior).fold(0.0, f32::max)
    );
    let json =
        serde_json::to_string(&Reference { probe, sensitivity }).map_err(|e| e.to_string())?;
    std::fs::write(&path, json).map_err(|e| e.to_string())?;
    Ok(path)
}

/// Runs one driver's suite in a child process; returns (name, passed, output).
fn run_child(d: &Driver, reference: &Path) -> (String, bool, String) {
    let exe = std::env::current_exe().expect("the test binary");
    let out = Command::new(exe)
        .args([CHILD_FLAG, &d.name])
        .env("VK_DRIVER_FILES", &d.manifest)
        .env("VK_ICD_FILENAMES", &d.manifest)
        .env_remove("VK_ADD_DRIVER_FILES")
        .env(REFERENCE_ENV, reference)
        .output();
    match out {
        Ok(o) => (
            d.name.clone(),
            o.status.success(),
            format!(
                "{}{}",
                String::from_utf8_lossy(&o.stdout),
                String::from_utf8_lossy(&o.stderr)
            ),
        ),
        Err(e) => (
            d.name.clone(),
            false,
            format!("cannot start the child: {e}"),
        ),
    }
}

/// What every case of a driver's suite gets.
struct Suite {
    driver: Driver,
    renderer: VulkanRenderer,
    probe: ProbeReport,
    reference: Reference,
}

type CaseFn = fn(&Suite) -> Result<String, String>;

/// The suite, in order.
const CASES: &[(&str, CaseFn)] = &[
    ("the loader opened this driver", opened),
    (
        "probe: precise blocks contraction; software builtins in spec",
        probed,
    ),
    ("example scenes f32 within the derived bounds", |s| {
        f32_group(s, "example/")
    }),
    ("example scenes f64", example_scenes_f64),
    ("each primitive, operator and warp alone, f32", |s| {
        f32_group(s, "feature/")
    }),
    ("random scenes f32", |s| f32_group(s, "random/")),
    (
        "software builtins: the f32 bounds of the system driver",
        software_builtins,
    ),
    (
        "tile and workgroup sizes do not change the image",
        tiles_and_workgroups,
    ),
    ("spare SIMD lanes: 64 spheres, odd workgroups", spare_lanes),
    (
        "compare --explain: the imprecise builtins account for the difference",
        explained,
    ),
    (
        "the oracle and the metamorphic relations over CI seeds",
        relations,
    ),
    ("the backend suite (tests/backend_suite)", backend_cases),
];

/// Every case of the backend suite (`tests/backend_suite`, stamped out for the CPU reference and
/// the system driver by `tests/backends.rs`) on this driver.
fn backend_cases(s: &Suite) -> Result<String, String> {
    let mut failures = Vec::new();
    for (name, case) in backend_suite::CASES {
        if let Err(e) = case(&s.renderer) {
            failures.push(format!("{name}: {e}"));
        }
    }
    if failures.is_empty() {
        Ok(format!("{} cases hold", backend_suite::CASES.len()))
    } else {
        Err(failures.join("\n"))
    }
}

/// The CI seeds of [`relations`]: the first of `tests/relations.rs`'s Vulkan seeds (each
/// compiles some 20 kernels per precision).
const RELATION_SEEDS: std::ops::Range<u64> = 0..1;

/// `tests/relations.rs` on this driver: every relation of the first CI seeds and their frames
/// against the oracle, in f32 (and f64 where the device has shaderFloat64), with the oracle's
/// tolerance derived from this driver's probe ([`oracle_support::DriverBuiltins`]).
fn relations(s: &Suite) -> Result<String, String> {
    use oracle_support::{Backend, DRIVER_BUILTINS, DriverBuiltins, STEPS_SHARE};
    let d =
        *DRIVER_BUILTINS.get_or_init(|| DriverBuiltins::from_probe(&s.probe, &s.reference.probe));
    use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
    let f64_device = s.renderer.context().info().shader_float64;
    let mut precisions = vec![Precision::F32];
    if f64_device {
        precisions.push(Precision::F64);
    }
    let mut all = Vec::new();
    let (cases, skipped) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let count = |_: &'static str, _: &sdfmarch::oracle::relate::RelationReport| {
        cases.fetch_add(1, Relaxed);
    };
    // Without shaderFloat64, the cases with an f64 frame (f32 against f64) cannot render.
    let skip = |c: &oracle_support::relations::Case| {
        let f64_frame = [c.a.backend, c.b.backend].contains(&Backend::Vulkan(Precision::F64));
        let no = f64_frame && !f64_device;
        if no {
            skipped.fetch_add(1, Relaxed);
        }
        no
    };
    let hooks = oracle_support::Hooks {
        measure: &count,
        skip: &skip,
    };
    for seed in RELATION_SEEDS {
        let scene = oracle_support::scene(seed);
        for &p in &precisions {
            all.extend(oracle_support::failures_of(
                Some(&s.renderer),
                Backend::Vulkan(p),
                &format!("seed {seed}"),
                &scene,
                seed,
                STEPS_SHARE,
                &hooks,
            ));
        }
    }
    if !all.is_empty() {
        return Err(format!("{} failures:\n{}", all.len(), all.join("\n")));
    }
    let f64_note = if f64_device {
        String::new()
    } else {
        format!(
            "; f64 SKIPPED (and {} 'f32 against f64' cases): the device lacks shaderFloat64",
            skipped.load(Relaxed)
        )
    };
    Ok(format!(
        "seeds {RELATION_SEEDS:?}: {} relation cases hold, every frame passes the oracle \
         (f32 tolerance: ULP factor {:.2}, sin/cos error {:.2e}){f64_note}",
        cases.load(Relaxed),
        d.ulp_factor,
        d.trig_abs
    ))
}

/// Runs one driver's suite in this process (the child); returns the exit status.
fn child(name: &str) -> i32 {
    let setup = || -> Result<Suite, String> {
        let driver = installed_drivers()?
            .into_iter()
            .find(|d| d.name == name)
            .ok_or_else(|| format!("no installed driver '{name}'"))?;
        let reference = std::env::var(REFERENCE_ENV)
            .map_err(|_| format!("{REFERENCE_ENV} is not set (run by the parent)"))?;
        let text = std::fs::read_to_string(&reference).map_err(|e| e.to_string())?;
        let reference: Reference = serde_json::from_str(&text).map_err(|e| e.to_string())?;
        let renderer = common::renderer();
        let probe = probe::probe(renderer.context(), &mut |_| {}).map_err(|e| e.to_string())?;
        Ok(Suite {
            driver,
            renderer,
            probe,
            reference,
        })
    };
    let suite = match setup() {
        Ok(s) => s,
        Err(e) => {
            println!("setup FAILED: {e}");
            return 1;
        }
    };
    let info = suite.renderer.context().info().clone();
    println!(
        "{}: {} ({} {}, version {})",
        suite.driver.name, info.name, info.driver_name, info.driver_info, info.driver_version
    );
    let mut failed = 0;
    for (what, case) in CASES {
        let start = Instant::now();
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| case(&suite)))
            .unwrap_or_else(|p| Err(panic_text(&p)));
        let s = start.elapsed().as_secs_f64();
        match result {
            Ok(note) => println!("test drivers::{name}::{what} ... ok ({s:.1} s) {note}"),
            Err(e) => {
                failed += 1;
                println!("test drivers::{name}::{what} ... FAILED ({s:.1} s)\n{e}");
            }
        }
    }
    let report = sdfmarch::render::teardown(suite.renderer.into_context());
    if !report.is_clean() {
        failed += 1;
        println!("teardown FAILED: {report}");
    }
    i32::from(failed > 0)
}

fn panic_text(p: &Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<String>()
        .cloned()
        .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_else(|| "panic".into())
}

fn opened(s: &Suite) -> Result<String, String> {
    let info = s.renderer.context().info();
    let Some(token) = s.driver.expected_token() else {
        return Ok(format!("{} (no token to check)", info.name));
    };
    let seen = format!("{} {} {}", info.name, info.driver_name, info.driver_info);
    if seen.contains(&token) {
        Ok(format!("'{token}' in '{seen}'"))
    } else {
        Err(format!(
            "{} ({}) was opened, not {}: '{seen}' lacks '{token}' (is the manifest's library \
             path absolute?)",
            info.name, info.driver_info, s.driver.package
        ))
    }
}

fn probed(s: &Suite) -> Result<String, String> {
    let p = &s.probe;
    if !p.contraction.precise_holds() {
        return Err(format!(
            "precise a * b + c came back fused on {} of {} inputs: the kernels' arithmetic is \
             not the reference's on this driver",
            p.contraction.precise_fused, p.contraction.inputs
        ));
    }
    let bad: Vec<String> = p
        .rows
        .iter()
        .filter(|r| r.source == Source::Software && !r.in_spec())
        .map(|r| format!("{} on {}: {:.2} ULP", r.builtin, r.range, r.max_ulps))
        .collect();
    if !bad.is_empty() {
        return Err(format!("software builtins out of spec: {}", bad.join("; ")));
    }
    let driver_out: Vec<String> = p.out_of_spec();
    Ok(format!(
        "sin/cos within {:.2e}, pow {:.2e}, sqrt {:.2} ULP, x/y {:.2} ULP; loop limit {:?}; \
         subnormals {}; {}",
        p.max_abs("sin")
            .unwrap_or(0.0)
            .max(p.max_abs("cos").unwrap_or(0.0)),
        p.max_abs("pow").unwrap_or(0.0),
        p.max_ulps("sqrt").unwrap_or(0.0),
        p.max_ulps("x / y").unwrap_or(0.0),
        p.loop_limit,
        p.denormals.verdict(),
        if driver_out.is_empty() {
            "every builtin in spec".to_string()
        } else {
            format!("OUT OF SPEC: {}", driver_out.join("; "))
        }
    ))
}

/// Renders `scene` on the driver and the CPU and checks them within `bounds`.
fn compare(
    s: &Suite,
    name: &str,
    scene: &Scene,
    size: (u32, u32),
    settings: &VulkanSettings,
    bounds: &Bounds,
) -> Result<(f32, usize), String> {
    let gpu = s
        .renderer
        .render(scene, size.0, size.1, settings, &mut |_, _| {})
        .map_err(|e| format!("{name}: {e}"))?;
    let cpu = sdfmarch::cpu::render(scene, size.0, size.1, settings.precision, &|_| {});
    let label = format!("{}-{}", s.driver.name, name.replace('/', "-"));
    within(&label, &cpu, &gpu.frame, bounds, scene.exposure as f32)
        .map(|d| (d.max_abs_interior, d.flips))
}

fn f32_settings() -> VulkanSettings {
    VulkanSettings {
        tile: [32, 32],
        ..VulkanSettings::default()
    }
}

/// The suite scenes of a group against the CPU, each within its bounds derived for this driver;
/// notes the worst interior difference and flips of the scenes whose bounds grew by more than
/// half.
fn f32_group(s: &Suite, group: &str) -> Result<String, String> {
    let mut notes = Vec::new();
    let (mut n, mut worst) = (0, 0.0f32);
    for sc in suite_scenes()
        .into_iter()
        .filter(|x| x.name.starts_with(group))
    {
        let sensitivity = s
            .reference
            .sensitivity
            .get(&sc.name)
            .copied()
            .ok_or_else(|| format!("the parent did not measure {}", sc.name))?;
        let uses = bounds::uses(&sc.scene);
        let (b, k, why) = bounds::derived_f32(&s.probe, &s.reference.probe, uses, sensitivity);
        let (d, flips) = compare(s, &sc.name, &sc.scene, sc.size, &f32_settings(), &b)?;
        n += 1;
        worst = worst.max(d);
        if k > 1.5 {
            notes.push(format!("{} {d:.1e}, {flips} flips ({why})", sc.name));
        }
    }
    Ok(format!(
        "{n} scenes, worst interior {worst:.1e}{}{}",
        if notes.is_empty() { "" } else { "; " },
        notes.join("; ")
    ))
}

fn example_scenes_f64(s: &Suite) -> Result<String, String> {
    let info = s.renderer.context().info();
    if !info.shader_float64 {
        return Ok(format!(
            "SKIPPED: {} lacks shaderFloat64 (the f64 kernels need it)",
            info.name
        ));
    }
    let settings = VulkanSettings {
        precision: Precision::F64,
        ..f32_settings()
    };
    for (name, scene) in common::example_scenes() {
        compare(s, &name, &scene, (48, 32), &settings, &F64)?;
    }
    Ok("every example scene within the f64 bounds".into())
}

fn software_builtins(s: &Suite) -> Result<String, String> {
    let settings = VulkanSettings {
        soft_builtins: SoftBuiltins::ALL,
        ..f32_settings()
    };
    let mut notes = Vec::new();
    for (name, scene) in common::example_scenes() {
        let (worst, _) = compare(
            s,
            &format!("{name}-soft"),
            &scene,
            (64, 48),
            &settings,
            &F32,
        )?;
        notes.push(format!("{name} {worst:.1e}"));
    }
    Ok(format!("within {:.0e}: {}", F32.interior, notes.join(", ")))
}

fn render(s: &Suite, scene: &Scene, size: (u32, u32), tile: [u32; 2], wg: [u32; 2]) -> Frame {
    let settings = VulkanSettings {
        tile,
        workgroup: wg,
        ..VulkanSettings::default()
    };
    s.renderer
        .render(scene, size.0, size.1, &settings, &mut |_, _| {})
        .unwrap_or_else(|e| panic!("tile {tile:?} workgroup {wg:?}: {e}"))
        .frame
}

fn tiles_and_workgroups(s: &Suite) -> Result<String, String> {
    let scene = Scene::seed();
    let base = render(s, &scene, (61, 37), [256, 256], [8, 8]);
    for (tile, wg) in [([61, 37], [1, 1]), ([13, 7], [32, 8]), ([64, 64], [64, 1])] {
        let f = render(s, &scene, (61, 37), tile, wg);
        if f != base {
            let d = sdfmarch::frame::diff::diff(&base, &f, 0.0).map_err(|e| e.to_string())?;
            return Err(format!(
                "tile {tile:?} workgroup {wg:?} changed the image: {}",
                d.summary()
            ));
        }
    }
    Ok("4 configurations bit-identical".into())
}

fn spare_lanes(s: &Suite) -> Result<String, String> {
    let scene = scaled_scene(64).expect("64 is a square");
    let base = render(s, &scene, (32, 24), [256, 256], [8, 8]);
    for wg in [[4, 4], [6, 6], [1, 1]] {
        let f = render(s, &scene, (32, 24), [256, 256], wg);
        if f != base {
            let d = sdfmarch::frame::diff::diff(&base, &f, 0.0).map_err(|e| e.to_string())?;
            return Err(format!(
                "workgroup {wg:?} changed the image: {}",
                d.summary()
            ));
        }
    }
    let hits = base.outcome_counts()[0];
    Ok(format!("{hits} hits with 8x8, 4x4, 6x6 and 1x1"))
}

/// `sdfmarch compare --explain` of the seed, this driver against the CPU: where the probe found
/// sin/cos more than ten times less precise than the reference's, the software sin/cos must
/// take away at least 90 % of the interior differences (SwiftShader: 99.8 % measured).
fn explained(s: &Suite) -> Result<String, String> {
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let o = common::run_sdfmarch(
        dir.path(),
        &[
            "compare",
            "--size",
            "64x48",
            "--side",
            "cpu:f32",
            "--side",
            "vulkan",
            "--explain",
            "-o",
            "x",
        ],
        &[],
    );
    let t = common::output_text(&o);
    if !o.status.success() {
        return Err(format!("compare --explain failed: {t}"));
    }
    let text =
        std::fs::read_to_string(dir.path().join("x/compare.json")).map_err(|e| e.to_string())?;
    let j: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let ratio =
        s.probe.max_abs("sin").unwrap_or(0.0) / s.reference.probe.max_abs("sin").unwrap_or(1.0);
    let Some(e) = j["explanations"].as_array().and_then(|a| a.first()) else {
        return Ok(format!(
            "nothing to explain: the pair agrees (sin/cos {ratio:.0}× the reference's error)"
        ));
    };
    let summary = e["summary"].as_str().unwrap_or_default().to_string();
    let trig = e["swaps"]
        .as_array()
        .and_then(|w| w.iter().find(|w| w["swap"] == "sin/cos"))
        .and_then(|w| w["interior_vanished"].as_f64())
        .ok_or_else(|| format!("no sin/cos swap in {e}"))?;
    if ratio > 10.0 && trig < 90.0 {
        return Err(format!(
            "sin/cos are {ratio:.0}× less precise than the reference's, but software sin/cos \
             took away only {trig:.1} % of the interior differences: {summary}"
        ));
    }
    Ok(summary)
}
