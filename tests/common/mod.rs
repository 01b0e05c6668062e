//! Helpers shared by the integration tests.
#![allow(dead_code)]

pub mod bounds;
pub mod doc_commands;
pub mod drivers;

use std::path::{Path, PathBuf};

use sdfmarch::frame::Frame;
use sdfmarch::gpu::GpuOptions;
use sdfmarch::render::VulkanRenderer;
use sdfmarch::scene::Scene;

/// Every shipped example scene (`scenes/*.ron`, not the subfolders), sorted by name.
pub fn example_scenes() -> Vec<(String, Scene)> {
    scenes_in(&Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes"))
}

/// The scenes of a folder, sorted by file name.
pub fn scenes_in(dir: &Path) -> Vec<(String, Scene)> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    paths.sort();
    paths
        .into_iter()
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().to_string();
            let scene = Scene::from_ron_file(&p).unwrap_or_else(|e| panic!("{e}"));
            (name, scene)
        })
        .collect()
}

/// Where tests write images for a failing check: `target/test-output/`.
pub fn output_dir() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("target/test-output");
    std::fs::create_dir_all(&dir).expect("create target/test-output");
    dir
}

/// Writes `<name>-expected.png`, `<name>-actual.png` and `<name>-difference.png` (wgpu's image
/// test convention) and returns the folder, for failure messages.
pub fn write_failure_images(name: &str, expected: &Frame, actual: &Frame, exposure: f32) -> String {
    let dir = output_dir();
    let _ = sdfmarch::frame::output::write_image(
        expected,
        exposure,
        &dir.join(format!("{name}-expected.png")),
    );
    let _ = sdfmarch::frame::output::write_image(
        actual,
        exposure,
        &dir.join(format!("{name}-actual.png")),
    );
    if let Ok(img) = sdfmarch::frame::diff::difference_image(expected, actual, 0.05) {
        let _ = img.save(dir.join(format!("{name}-difference.png")));
    }
    format!(
        "{}/{name}-{{expected,actual,difference}}.png",
        dir.display()
    )
}

/// Runs the `sdfmarch` binary in `dir` with `args` and the extra environment `env`.
pub fn run_sdfmarch(
    dir: &Path,
    args: &[&str],
    env: &[(&str, &std::ffi::OsStr)],
) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_sdfmarch"))
        .args(args)
        .envs(env.iter().copied())
        .current_dir(dir)
        .output()
        .expect("run sdfmarch")
}

/// `sdfmarch ARGS` in `dir` under the validation layer (a message of warning or error severity
/// makes the command fail), its caches (kernels, tuning) inside `dir`, not the user's.
pub fn run_validated(dir: &Path, args: &[&str]) -> std::process::Output {
    let cache = dir.join(".cache");
    run_sdfmarch(
        dir,
        args,
        &[
            ("SDFMARCH_VALIDATION", "1".as_ref()),
            ("SDFMARCH_CACHE_DIR", cache.as_os_str()),
        ],
    )
}

/// [`run_validated`] of `args`, which must fail: a non-zero exit whose output names `needle`,
/// and no panic.
pub fn assert_refused(dir: &Path, args: &[&str], needle: &str) {
    let o = run_validated(dir, args);
    assert!(!o.status.success(), "{args:?} succeeded");
    let t = output_text(&o);
    assert!(t.contains(needle), "{args:?}: {t}");
    assert!(!t.contains("panicked"), "{args:?}: {t}");
}

/// A command's stdout and stderr, one after the other.
pub fn output_text(o: &std::process::Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// A renderer on the default Vulkan device with the validation layer on, or a panic that says
/// how to install lavapipe.
pub fn renderer() -> VulkanRenderer {
    VulkanRenderer::new(&GpuOptions {
        validation: true,
        ..GpuOptions::default()
    })
    .unwrap_or_else(|e| {
        panic!(
            "no Vulkan device for the GPU tests: {e} (install mesa-vulkan-drivers, libvulkan1 and \
             vulkan-validationlayers: scripts/install-deps.sh)"
        )
    })
}

/// A flat grid of `n` spheres (the scene of docs/scale.md's large-scene figures), as RON.
pub fn sphere_grid(n: usize) -> String {
    let side = (n as f64).sqrt().ceil() as usize;
    let step = 20.0 / side as f64;
    let items: Vec<String> = (0..n)
        .map(|i| {
            let (x, z) = (i % side, i / side);
            format!(
                "Translate(offset: ({:.4}, 0.0, {:.4}), child: Sphere(radius: {:.4}))",
                -10.0 + x as f64 * step,
                -10.0 + z as f64 * step,
                0.4 * step
            )
        })
        .collect();
    format!(
        "Scene(camera: (eye: (0.0, 8.0, -14.0), target: (0.0, 0.0, 0.0), up: (0.0, 1.0, 0.0), \
         fov: 50.0), lights: [Point(position: (-4.0, 7.0, -6.0), color: (1.0, 1.0, 1.0), \
         intensity: 1.0)], root: Union([{}]))",
        items.join(",\n")
    )
}
