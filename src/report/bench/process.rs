//! The compile measurement in new processes: `sdfmarch render` of a PNG run twice on one scene,
//! the first on an empty cache folder, the second on the folder the first filled — scene to
//! pipeline ready as a user's first and second render see it, the one-time costs of a process
//! (the driver's first pipeline, the memory a kernel is read into, SPIR-V validation) in it,
//! none of them paid before by the bench's own process.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::render::KernelSource;
use crate::render::tuning::CACHE_DIR_ENV;
use crate::scene::Scene;

use super::*;

/// The `sdfmarch` executable the compile measurement runs `render` in, as new processes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RenderProcess {
    exe: PathBuf,
}

impl RenderProcess {
    /// The `sdfmarch` binary at `exe` (the command line's own: [`std::env::current_exe`]; a
    /// test's: `env!("CARGO_BIN_EXE_sdfmarch")`).
    pub fn new(exe: impl Into<PathBuf>) -> RenderProcess {
        RenderProcess { exe: exe.into() }
    }

    /// Renders `scene_file` to `png` as `sdfmarch render` with the cache folder `cache` (its
    /// kernel cache in `cache/kernels`) on the device at `device` (its index), the bench's
    /// tile and workgroup, validation as the spec asks; validation problems go to `found`.
    fn render(&self, job: &ProcessJob<'_>, png: &Path, found: &mut Vec<String>) -> Result<Ready> {
        let json = png.with_extension("json");
        let (w, h) = job.size;
        let mut cmd = Command::new(&self.exe);
        cmd.arg("render")
            .arg(job.scene_file)
            .args(["--size", &format!("{w}x{h}")])
            .args([
                "--tile",
                &format!("{}x{}", job.spec.tile[0], job.spec.tile[1]),
            ])
            .args([
                "--workgroup",
                &format!("{}x{}", job.spec.workgroup[0], job.spec.workgroup[1]),
            ])
            .args(["--device", &job.device.to_string()])
            .arg("-o")
            .arg(png)
            .arg("--json")
            .arg(&json)
            .arg("--quiet")
            .env(CACHE_DIR_ENV, job.cache)
            .stdin(Stdio::null());
        if job.spec.gpu.validation {
            cmd.arg("--validation");
        }
        let what = format!(
            "`{} render {}`",
            self.exe.display(),
            job.scene_file.display()
        );
        let out = cmd
            .output()
            .map_err(|e| BenchError::Process(format!("cannot start {what}: {e}")))?;
        let stderr = String::from_utf8_lossy(&out.stderr);
        if out.status.code() == Some(3) {
            found.extend(
                stderr
                    .lines()
                    .filter(|l| l.starts_with("  "))
                    .map(|l| format!("{}: {}", job.name, l.trim())),
            );
        }
        if !out.status.success() && !json.exists() {
            return Err(BenchError::Process(format!(
                "{what} failed ({}): {}",
                out.status,
                stderr.trim()
            )));
        }
        let text = std::fs::read_to_string(&json)
            .map_err(|e| BenchError::Process(format!("{what} wrote no report: {e}")))?;
        Ready::of_json(&text).map_err(|e| BenchError::Process(format!("{what}'s report: {e}")))
    }
}

/// One scene's compile measurement.
struct ProcessJob<'a> {
    spec: &'a BenchSpec,
    name: &'a str,
    scene_file: &'a Path,
    cache: &'a Path,
    device: usize,
    size: (u32, u32),
}

/// What a render process's `--json` says of its kernel.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Ready {
    /// `compile_s`: scene to pipeline ready.
    total_s: f64,
    kernel_s: f64,
    compiler_startup_s: f64,
    pipeline_s: f64,
    warmup_s: f64,
    /// What of `total_s` came after the device was open.
    after_device_s: f64,
    source: KernelSource,
    /// `wall_s`: from opening the device to the frame in memory.
    wall_s: f64,
}

impl Ready {
    /// Reads `render --json`'s report (docs/schema/render.schema.json).
    fn of_json(text: &str) -> std::result::Result<Ready, String> {
        let v: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let num = |v: &serde_json::Value, k: &str| {
            v[k].as_f64()
                .filter(|x| x.is_finite() && *x >= 0.0)
                .ok_or_else(|| format!("no `{k}`"))
        };
        let ready = &v["ready"];
        let source = match v["kernel_source"].as_str() {
            Some("compiled") => KernelSource::Compiled,
            Some("memory") => KernelSource::Memory,
            Some("disk") => KernelSource::Disk,
            other => return Err(format!("kernel_source {other:?}")),
        };
        Ok(Ready {
            total_s: num(&v, "compile_s")?,
            kernel_s: num(ready, "kernel_s")?,
            compiler_startup_s: num(ready, "compiler_startup_s")?,
            pipeline_s: num(ready, "pipeline_s")?,
            warmup_s: num(ready, "warmup_s")?,
            after_device_s: num(ready, "after_device_s")?,
            source,
            wall_s: num(&v, "wall_s")?,
        })
    }
}

/// Compiles and renders `scene` (the seed or a scaled scene, `name`, already new to every cache:
/// [`seed_new_to_every_cache`]) as `sdfmarch render` of a PNG does, in a new process with an
/// empty cache folder (under `root`), then in another on the same folder (what a user's second
/// render sees), on the device at index `device`.
pub(super) fn measure_compile(
    spec: &BenchSpec,
    process: &RenderProcess,
    (root, device): (&Path, usize),
    (name, scene): (&str, Scene),
    size: (u32, u32),
    found: &mut Vec<String>,
) -> Result<CompileReport> {
    let cache = root.join(name);
    let io = |e: std::io::Error| BenchError::Process(format!("{}: {e}", cache.display()));
    std::fs::create_dir_all(&cache).map_err(io)?;
    let scene_file = cache.join("scene.ron");
    std::fs::write(&scene_file, scene.to_ron()).map_err(io)?;
    let job = ProcessJob {
        spec,
        name,
        scene_file: &scene_file,
        cache: &cache,
        device,
        size,
    };
    let (cold_png, warm_png) = (cache.join("cold.png"), cache.join("warm.png"));
    let cold = process.render(&job, &cold_png, found)?;
    let warm = process.render(&job, &warm_png, found)?;
    let pixels = |p: &Path| image::open(p).map(|i| i.into_rgb8().into_raw()).ok();
    let identical = pixels(&cold_png).is_some_and(|a| Some(a) == pixels(&warm_png));
    let pipeline_cache = cache
        .join("kernels")
        .join(crate::render::PIPELINE_CACHE_FILE);
    Ok(CompileReport {
        cold_s: cold.total_s,
        cold_compiler_startup_s: cold.compiler_startup_s,
        cold_compile_s: cold.kernel_s - cold.compiler_startup_s,
        cold_pipeline_s: cold.pipeline_s,
        cold_warmup_s: cold.warmup_s,
        cold_render_s: cold.wall_s,
        cold_after_device_s: cold.after_device_s,
        cold_source: cold.source,
        warm_s: warm.total_s,
        warm_compile_s: warm.kernel_s,
        warm_pipeline_s: warm.pipeline_s,
        warm_warmup_s: warm.warmup_s,
        warm_source: warm.source,
        warm_render_s: warm.wall_s,
        warm_after_device_s: warm.after_device_s,
        pipeline_cache_bytes: std::fs::metadata(&pipeline_cache).map_or(0, |m| m.len()),
        identical,
        max_steps: scene.settings.max_steps,
        scene: name.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_render_report_is_read_and_a_bad_one_refused() {
        let good = r#"{"compile_s": 0.03, "wall_s": 0.2, "kernel_source": "disk",
            "ready": {"kernel_s": 0.01, "compiler_startup_s": 0.0, "pipeline_s": 0.015,
            "warmup_s": 0.005, "after_device_s": 0.02}}"#;
        let r = Ready::of_json(good).unwrap();
        assert_eq!(
            (r.source, r.kernel_s, r.wall_s),
            (KernelSource::Disk, 0.01, 0.2)
        );
        for bad in [
            good.replace("\"disk\"", "\"tape\""),
            good.replace("\"pipeline_s\": 0.015,", ""),
            good.replace("0.03", "-1"),
            good.replace(r#""ready": {"#, r#""ready": null, "x": {"#),
            "not json".to_string(),
        ] {
            assert!(Ready::of_json(&bad).is_err(), "{bad}");
        }
    }
}
