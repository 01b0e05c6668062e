//! The compile measurement in new processes: `sdfmarch render` of a PNG run twice on one scene,
//! the first on an empty cache folder, the second on the folder the first filled — scene to
//! pipeline ready as a user's first and second render see it, the one-time costs of a process
//! (the driver's first pipeline, the memory a kernel is read into, SPIR-V validation) in it,
//! none of them paid before by the bench's own process.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use serde::Deserialize;

use crate::render::KernelSource;
use crate::render::tuning::CACHE_DIR_ENV;
use crate::report::common::schema::Ready;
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
    fn render(
        &self,
        job: &ProcessJob<'_>,
        png: &Path,
        found: &mut Vec<String>,
    ) -> Result<RenderSummary> {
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
        RenderSummary::of_json(&text)
            .map_err(|e| BenchError::Process(format!("{what}'s report: {e}")))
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

/// What the bench reads of a render process's `--json` (docs/schema/render.schema.json); the
/// rest of the report is not needed.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
struct RenderSummary {
    /// Scene to pipeline ready.
    compile_s: f64,
    /// From opening the device to the frame in memory.
    wall_s: f64,
    kernel_source: KernelSource,
    /// `compile_s` in its parts.
    ready: Ready,
}

impl RenderSummary {
    /// Reads `render --json`'s report: every field above present, every time finite and
    /// positive or zero.
    fn of_json(text: &str) -> std::result::Result<RenderSummary, String> {
        let r: RenderSummary = serde_json::from_str(text).map_err(|e| e.to_string())?;
        let k = r.ready;
        let times = [r.compile_s, r.wall_s, k.kernel_s, k.compiler_startup_s];
        let times = times
            .into_iter()
            .chain([k.pipeline_s, k.warmup_s, k.after_device_s]);
        match times.into_iter().find(|t| !t.is_finite() || *t < 0.0) {
            Some(t) => Err(format!("a time of {t} s")),
            None => Ok(r),
        }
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
    let (c, w) = (cold.ready, warm.ready);
    Ok(CompileReport {
        cold_s: cold.compile_s,
        cold_compiler_startup_s: c.compiler_startup_s,
        cold_compile_s: c.kernel_s - c.compiler_startup_s,
        cold_pipeline_s: c.pipeline_s,
        cold_warmup_s: c.warmup_s,
        cold_render_s: cold.wall_s,
        cold_after_device_s: c.after_device_s,
        cold_source: cold.kernel_source,
        warm_s: warm.compile_s,
        warm_compile_s: w.kernel_s,
        warm_pipeline_s: w.pipeline_s,
        warm_warmup_s: w.warmup_s,
        warm_source: warm.kernel_source,
        warm_render_s: warm.wall_s,
        warm_after_device_s: w.after_device_s,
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
        let r = RenderSummary::of_json(good).unwrap();
        assert_eq!(
            (r.kernel_source, r.ready.kernel_s, r.wall_s),
            (KernelSource::Disk, 0.01, 0.2)
        );
        for bad in [
            good.replace("\"disk\"", "\"tape\""),
            good.replace("\"pipeline_s\": 0.015,", ""),
            good.replace("0.03", "-1"),
            good.replace(r#""ready": {"#, r#""ready": null, "x": {"#),
            "not json".to_string(),
        ] {
            assert!(RenderSummary::of_json(&bad).is_err(), "{bad}");
        }
    }
}
