//! The compile measurement in new processes: `sdfmarch render` of a PNG run twice on one scene,
//! the first on an empty cache folder, the second on the folder the first filled, a few runs
//! of that pair per scene, their medians and spread reported — scene to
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
        // The driver's shader cache in the measurement's own folder, for both processes: empty
        // for the first, the first's for the second, whatever this machine's drivers compiled
        // before (the nonce alone draws from a few thousand kernels, and a Mesa cache that
        // lives across bench and test runs holds some of them).
        let driver_cache = job.cache.join(DRIVER_CACHE_DIR);
        for var in DRIVER_CACHE_ENV {
            cmd.env(var, &driver_cache);
        }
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

/// The folder, in a measurement's cache folder, that holds the driver's shader cache.
const DRIVER_CACHE_DIR: &str = "driver";

/// The variables that put a driver's shader cache in a folder of ours: Mesa's (lavapipe, the
/// Mesa GPU drivers; it keeps its files in a `mesa_shader_cache` folder inside) and NVIDIA's.
const DRIVER_CACHE_ENV: [&str; 2] = ["MESA_SHADER_CACHE_DIR", "__GL_SHADER_DISK_CACHE_PATH"];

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
        let times = [
            r.compile_s,
            r.wall_s,
            k.kernel_s,
            k.compiler_startup_s,
            k.pipeline_s,
            k.warmup_s,
            k.after_device_s,
        ];
        match times.into_iter().find(|t| !t.is_finite() || *t < 0.0) {
            Some(t) => Err(format!("a time of {t} s")),
            None => Ok(r),
        }
    }
}

/// The compile measurement of one scene, [`BenchSpec::compile_runs`] times: `scene_of(k)` is
/// the scene of run `k` (0, 1, …), each new to every cache ([`seed_new_to_every_cache`]), each
/// run in its own folder under `root`; the runs combined ([`combine_runs`]).
pub(super) fn measure_compile_runs(
    spec: &BenchSpec,
    process: &RenderProcess,
    (root, device): (&Path, usize),
    (name, scene_of): (&str, &dyn Fn(u32) -> Scene),
    size: (u32, u32),
    found: &mut Vec<String>,
) -> Result<CompileReport> {
    let mut runs = Vec::with_capacity(spec.compile_runs);
    for k in 0..spec.compile_runs {
        let folder = root.join(format!("{name}-{k}"));
        let at = (folder.as_path(), device);
        let scene = scene_of(k as u32);
        runs.push(measure_compile(
            spec,
            process,
            at,
            (name, scene),
            size,
            found,
        )?);
    }
    Ok(combine_runs(runs))
}

/// Runs of one scene's compile measurement as one report: the medians of their cold and warm
/// figures (of an even count, the lower middle), each with the parts of the run it came from,
/// every run's figures, the first source that was not the expected one (a cold kernel not
/// compiled, a warm one not from the disk), and whether every run's images were identical.
pub(super) fn combine_runs(runs: Vec<CompileReport>) -> CompileReport {
    assert!(!runs.is_empty(), "at least one run");
    let median = |of: fn(&CompileReport) -> f64| {
        let mut order: Vec<usize> = (0..runs.len()).collect();
        order.sort_by(|&a, &b| of(&runs[a]).total_cmp(&of(&runs[b])));
        order[(order.len() - 1) / 2]
    };
    let (cold, warm) = (median(|r| r.cold_s), median(|r| r.warm_s));
    let first_other = |of: fn(&CompileReport) -> KernelSource, expected| {
        runs.iter()
            .map(of)
            .find(|&s| s != expected)
            .unwrap_or(expected)
    };
    let w = &runs[warm];
    CompileReport {
        warm_s: w.warm_s,
        warm_compile_s: w.warm_compile_s,
        warm_pipeline_s: w.warm_pipeline_s,
        warm_warmup_s: w.warm_warmup_s,
        warm_render_s: w.warm_render_s,
        warm_after_device_s: w.warm_after_device_s,
        cold_source: first_other(|r| r.cold_source, KernelSource::Compiled),
        warm_source: first_other(|r| r.warm_source, KernelSource::Disk),
        cold_runs_s: runs.iter().map(|r| r.cold_s).collect(),
        warm_runs_s: runs.iter().map(|r| r.warm_s).collect(),
        identical: runs.iter().all(|r| r.identical),
        ..runs[cold].clone()
    }
}

/// Compiles and renders `scene` (the seed or a scaled scene, `name`, already new to every cache:
/// [`seed_new_to_every_cache`]) as `sdfmarch render` of a PNG does, in a new process with an
/// empty cache folder (`root`), then in another on the same folder (what a user's second
/// render sees), on the device at index `device`: one run.
fn measure_compile(
    spec: &BenchSpec,
    process: &RenderProcess,
    (cache, device): (&Path, usize),
    (name, scene): (&str, Scene),
    size: (u32, u32),
    found: &mut Vec<String>,
) -> Result<CompileReport> {
    let io = |e: std::io::Error| BenchError::Process(format!("{}: {e}", cache.display()));
    std::fs::create_dir_all(cache.join(DRIVER_CACHE_DIR)).map_err(io)?;
    let scene_file = cache.join("scene.ron");
    std::fs::write(&scene_file, scene.to_ron()).map_err(io)?;
    let job = ProcessJob {
        spec,
        name,
        scene_file: &scene_file,
        cache,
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
        cold_runs_s: vec![cold.compile_s],
        warm_runs_s: vec![warm.compile_s],
        pipeline_cache_bytes: std::fs::metadata(&pipeline_cache).map_or(0, |m| m.len()),
        identical,
        max_steps: scene.settings.max_steps,
        scene: name.to_string(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run whose figures are `cold` and `warm`, its parts telling which run it is.
    fn run(
        k: u32,
        (cold, warm): (f64, f64),
        sources: (KernelSource, KernelSource),
    ) -> CompileReport {
        CompileReport {
            cold_s: cold,
            cold_compiler_startup_s: 0.0,
            cold_compile_s: cold,
            cold_pipeline_s: 0.0,
            cold_warmup_s: 0.0,
            cold_render_s: 1.0,
            cold_after_device_s: cold,
            cold_source: sources.0,
            warm_s: warm,
            warm_compile_s: warm,
            warm_pipeline_s: 0.0,
            warm_warmup_s: 0.0,
            warm_source: sources.1,
            warm_render_s: 1.0,
            warm_after_device_s: warm,
            cold_runs_s: vec![cold],
            warm_runs_s: vec![warm],
            pipeline_cache_bytes: u64::from(k),
            identical: k != 7,
            max_steps: k,
            scene: "seed".into(),
        }
    }

    #[test]
    fn runs_combine_into_their_medians_with_the_median_runs_parts() {
        let ok = (KernelSource::Compiled, KernelSource::Disk);
        let runs = vec![
            run(0, (0.30, 0.020), ok),
            run(1, (0.20, 0.030), ok),
            run(2, (0.25, 0.010), ok),
        ];
        let c = combine_runs(runs.clone());
        // The cold median is run 2's, the warm median run 0's.
        assert_eq!((c.cold_s, c.cold_compile_s, c.max_steps), (0.25, 0.25, 2));
        assert_eq!((c.warm_s, c.warm_compile_s), (0.020, 0.020));
        assert_eq!(c.cold_runs_s, [0.30, 0.20, 0.25]);
        assert_eq!(c.warm_runs_s, [0.020, 0.030, 0.010]);
        assert_eq!(
            (c.cold_source, c.warm_source, c.identical),
            (ok.0, ok.1, true)
        );
        // Of two, the lower; one run is itself.
        let two = combine_runs(runs[..2].to_vec());
        assert_eq!((two.cold_s, two.warm_s), (0.20, 0.020));
        assert_eq!(combine_runs(runs[..1].to_vec()), runs[0]);
        // A run that was not compiled cold, or not read warm, or drew another picture, shows.
        let odd = run(7, (0.1, 0.1), (KernelSource::Disk, KernelSource::Compiled));
        let c = combine_runs(vec![runs[0].clone(), odd, runs[1].clone()]);
        assert_eq!(
            (c.cold_source, c.warm_source, c.identical),
            (KernelSource::Disk, KernelSource::Compiled, false)
        );
    }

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
