//! Rendering the sides (here or in a child process) and diffing every pair.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::Precision;
use crate::frame::Frame;
use crate::frame::diff::{self, DiffStats};
use crate::render::{DeviceSelector, GpuOptions, Severity, VulkanRenderer, render_cpu, teardown};
use crate::scene::Scene;

use super::*;

/// A side's frame with what it rendered on.
#[derive(Debug, Clone)]
pub struct SideRender {
    /// The frame.
    pub frame: Frame,
    /// The side's description.
    pub info: SideInfo,
}

impl SideRender {
    /// A side whose frame comes from elsewhere (a file, a test), with backend `frame`.
    pub fn from_frame(index: usize, label: &str, frame: Frame) -> SideRender {
        SideRender {
            info: SideInfo {
                index,
                label: label.to_string(),
                spec: "frame".into(),
                backend: "frame".into(),
                precision: Precision::F32,
                device: "given frame".into(),
                device_type: String::new(),
                driver: String::new(),
                driver_info: String::new(),
                driver_version: String::new(),
                api_version: String::new(),
                device_uuid: String::new(),
                subgroup_size: 0,
                child_pid: None,
                env: Vec::new(),
                wall_s: 0.0,
                compile_s: 0.0,
                gpu_s: None,
                validation: None,
                teardown_clean: None,
            },
            frame,
        }
    }
}

/// Renders a side in this process (its `env:`/`icd:` parts, if any, are ignored: the caller is
/// the child that has them).
pub(super) fn render_here(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let (w, h) = (settings.width, settings.height);
    let blank = SideRender::from_frame(index, &side.label, Frame::new(0, 0)).info;
    match &side.target {
        Target::Cpu { precision } => {
            let precision = precision.unwrap_or(settings.precision);
            let r = render_cpu(scene, w, h, precision, &|_| {});
            let threads = rayon::current_num_threads();
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "cpu".into(),
                    precision,
                    device: format!(
                        "{} ({threads} rayon thread{})",
                        crate::report::common::machine::cpu_model()
                            .unwrap_or_else(|| "host CPU".into()),
                        if threads == 1 { "" } else { "s" }
                    ),
                    device_type: "host".into(),
                    driver: "sdfmarch CPU reference".into(),
                    driver_info: format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
                    driver_version: env!("CARGO_PKG_VERSION").into(),
                    wall_s: r.wall.as_secs_f64(),
                    ..blank
                },
            })
        }
        Target::Vulkan { device } => {
            let selector = device
                .as_deref()
                .map(str::parse::<DeviceSelector>)
                .transpose()?;
            let renderer = VulkanRenderer::new(&GpuOptions {
                device: selector,
                validation: settings.validation,
                ..GpuOptions::default()
            })
            .map_err(|e| format!("opening the Vulkan device: {e}"))?;
            let dev = renderer.context().info().clone();
            let result = renderer.render(scene, w, h, &settings.vulkan(), &mut |_, _| {});
            let report = teardown(renderer.into_context());
            let r = result.map_err(|e| format!("rendering on {}: {e}", dev.name))?;
            Ok(SideRender {
                frame: r.frame,
                info: SideInfo {
                    spec: side.spec.clone(),
                    backend: "vulkan".into(),
                    precision: settings.precision,
                    device: dev.name,
                    device_type: dev.device_type,
                    driver: dev.driver_name,
                    driver_info: dev.driver_info,
                    driver_version: dev.driver_version,
                    api_version: dev.api_version,
                    device_uuid: dev.device_uuid,
                    subgroup_size: dev.subgroup_size,
                    wall_s: r.wall.as_secs_f64(),
                    compile_s: (r.compile + r.pipeline).as_secs_f64(),
                    gpu_s: r
                        .timing
                        .as_ref()
                        .and_then(|t| t.gpu_sum_ns)
                        .map(|ns| ns * 1e-9),
                    validation: settings.validation.then(|| ValidationSummary {
                        messages: report.messages,
                        problems: report
                            .problems
                            .iter()
                            .filter(|m| m.severity >= Severity::Warning)
                            .map(|m| m.to_string())
                            .collect(),
                    }),
                    teardown_clean: Some(report.leaked.is_empty()),
                    ..blank
                },
            })
        }
    }
}

/// The job a parent hands to a child process.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct ChildJob {
    index: usize,
    side: String,
    scene_ron: String,
    scene_hash: u64,
    settings: CompareSettings,
    /// The variables the parent set, which the child reports back as it sees them.
    env: Vec<(String, String)>,
    frame_path: PathBuf,
    info_path: PathBuf,
}

/// What a child writes beside the frame.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct ChildResult {
    info: SideInfo,
    /// The job's variables as the child saw them (`None` when unset).
    env_seen: Vec<(String, Option<String>)>,
}

/// Runs a child job (what `sdfmarch compare --child-job FILE` does): renders the job's side in
/// this process and writes the frame and its description where the job says.
pub fn run_child_job(path: &Path) -> Result<()> {
    let fail = |message: String| CompareError::Child {
        path: path.to_path_buf(),
        message,
    };
    let text = std::fs::read_to_string(path).map_err(|e| fail(e.to_string()))?;
    let job: ChildJob = serde_json::from_str(&text).map_err(|e| fail(e.to_string()))?;
    let scene = Scene::from_ron_str(&job.scene_ron, "the parent's scene").map_err(|e| {
        fail(format!(
            "the scene did not survive the trip to the child: {e}"
        ))
    })?;
    if scene.content_hash() != job.scene_hash {
        return Err(fail(format!(
            "the scene changed on the way to the child (hash {:016x}, expected {:016x})",
            scene.content_hash(),
            job.scene_hash
        )));
    }
    let side: Side = job.side.parse()?;
    let mut render =
        render_here(job.index, &side, &scene, &job.settings).map_err(CompareError::Render)?;
    render.info.child_pid = Some(std::process::id());
    let result = ChildResult {
        info: render.info,
        env_seen: job
            .env
            .iter()
            .map(|(k, _)| (k.clone(), std::env::var(k).ok()))
            .collect(),
    };
    crate::frame::codec::write_frame_file(&render.frame, &job.frame_path)
        .map_err(|e| fail(e.to_string()))?;
    let json = serde_json::to_string(&result).map_err(|e| fail(e.to_string()))?;
    crate::files::write_bytes(&job.info_path, json.as_bytes()).map_err(|e| fail(e.to_string()))
}

/// A scratch folder for one child job: private (mode 0700, a random name made with `O_EXCL`
/// semantics, never an existing folder), removed on drop and on SIGINT/SIGTERM
/// ([`crate::files::scratch_dir`]).
pub(super) struct Scratch(crate::files::ScratchDir);

impl Scratch {
    fn new() -> crate::files::Result<Scratch> {
        crate::files::scratch_dir("sdfmarch-compare").map(Scratch)
    }

    fn path(&self) -> &Path {
        self.0.path()
    }
}

/// The last lines of a child's stderr, without the CLI's `error: ` prefix.
pub(super) fn child_message(stderr: &[u8]) -> String {
    let text = String::from_utf8_lossy(stderr);
    let lines: Vec<&str> = text.lines().filter(|l| !l.trim().is_empty()).collect();
    let tail = lines[lines.len().saturating_sub(6)..].join("\n");
    tail.strip_prefix("error: ").unwrap_or(&tail).to_string()
}

pub(super) fn render_in_child(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let mut side = side.clone();
    if let Some(icd) = &side.icd {
        let abs = std::fs::canonicalize(icd)
            .map_err(|e| format!("the ICD manifest {} cannot be read: {e}", icd.display()))?;
        if !abs.is_file() {
            return Err(format!("the ICD manifest {} is not a file", icd.display()));
        }
        side.icd = Some(abs);
    }
    let exe = match &settings.executable {
        Some(p) => p.clone(),
        None => std::env::current_exe()
            .map_err(|e| format!("cannot find the sdfmarch executable for the child: {e}"))?,
    };
    let scratch = Scratch::new().map_err(|e| format!("cannot make a scratch folder: {e}"))?;
    let env = side.child_env();
    let job = ChildJob {
        index,
        side: side.target.spec(),
        scene_ron: scene.to_ron(),
        scene_hash: scene.content_hash(),
        settings: settings.clone(),
        env: env.clone(),
        frame_path: scratch.path().join("frame.bin"),
        info_path: scratch.path().join("info.json"),
    };
    let job_path = scratch.path().join("job.json");
    let json = serde_json::to_string(&job).map_err(|e| e.to_string())?;
    crate::files::write_bytes(&job_path, json.as_bytes()).map_err(|e| e.to_string())?;
    let mut cmd = Command::new(&exe);
    cmd.args(CHILD_ARGS).arg(&job_path);
    if side.icd.is_some() {
        // Only the named driver: drop additions the parent's environment may make.
        cmd.env_remove("VK_ADD_DRIVER_FILES");
    }
    cmd.envs(env.iter().map(|(k, v)| (k, v)));
    let out = cmd
        .output()
        .map_err(|e| format!("cannot start the child {}: {e}", exe.display()))?;
    if !out.status.success() {
        return Err(format!(
            "the child process failed ({}): {}",
            out.status,
            child_message(&out.stderr)
        ));
    }
    let frame = crate::frame::codec::read_frame_file(&job.frame_path)
        .map_err(|e| format!("reading the child's frame: {e}"))?;
    let text = std::fs::read_to_string(&job.info_path)
        .map_err(|e| format!("reading the child's description: {e}"))?;
    let result: ChildResult =
        serde_json::from_str(&text).map_err(|e| format!("the child's description: {e}"))?;
    for ((k, v), (seen_k, seen)) in env.iter().zip(&result.env_seen) {
        if k != seen_k || seen.as_deref() != Some(v.as_str()) {
            return Err(format!(
                "the child did not see {k}={v} (it saw {})",
                seen.as_deref().unwrap_or("nothing")
            ));
        }
    }
    if result.env_seen.len() != env.len() {
        return Err("the child reported another environment than it was given".into());
    }
    if (frame.width, frame.height) != (settings.width, settings.height) {
        return Err(format!(
            "the child rendered {}x{}, not {}x{}",
            frame.width, frame.height, settings.width, settings.height
        ));
    }
    let mut info = result.info;
    info.label = side.label.clone();
    info.spec = side.spec.clone();
    info.env = env;
    Ok(SideRender { frame, info })
}

/// Renders one side (`index` is its 1-based position), in this process or in a child; errors
/// name the side.
pub fn render_side(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> Result<SideRender> {
    let start = Instant::now();
    let result = if side.in_child() {
        render_in_child(index, side, scene, settings)
    } else {
        render_here(index, side, scene, settings)
    };
    let mut r = result.map_err(|message| CompareError::Side {
        index,
        label: side.label.clone(),
        spec: side.spec.clone(),
        message,
    })?;
    r.info.index = index;
    r.info.label = side.label.clone();
    if side.in_child() {
        // The child's own time excludes process start and loading; report what the user waited.
        r.info.wall_s = start.elapsed().as_secs_f64();
    }
    Ok(r)
}

/// Compares side B against side A with an interior tolerance and checks the thresholds.
pub fn pair_report(
    a: &SideRender,
    b: &SideRender,
    tolerance: f32,
    thresholds: &Thresholds,
) -> Result<PairReport> {
    let stats = diff::diff(&a.frame, &b.frame, tolerance).map_err(|source| CompareError::Diff {
        a: a.info.index,
        b: b.info.index,
        source,
    })?;
    let mut failures = Vec::new();
    // Pixels a side could not compute are no measurement of it, whatever the thresholds.
    for side in [a, b] {
        let cut = side.frame.loop_limited();
        if cut > 0 {
            failures.push(format!(
                "side {} '{}' did not compute {cut} pixels: {} ended the kernel's loops early \
                 (its loop limit; outcome 'loop limit' in the frame)",
                side.info.index, side.info.label, side.info.device
            ));
        }
    }
    if let Some(max) = thresholds.max_rmse
        && (stats.rmse.is_nan() || stats.rmse > max)
    {
        failures.push(format!("RMSE {:.3e} > --max-rmse {max:.3e}", stats.rmse));
    }
    if let Some(max) = thresholds.max_interior_pixels
        && stats.interior_differ > max
    {
        failures.push(format!(
            "{} interior pixels beyond the tolerance {tolerance:.1e} > --max-interior-pixels {max}",
            stats.interior_differ
        ));
    }
    Ok(PairReport {
        a: a.info.index,
        b: b.info.index,
        a_label: a.info.label.clone(),
        b_label: b.info.label.clone(),
        percent: PairPercent {
            agree: stats.percent(stats.agree),
            interior_differ: stats.percent(stats.interior_differ),
            flips: stats.percent(stats.flips),
        },
        heat_scale: default_heat_scale(&stats),
        stats,
        heat_map: None,
        pass: failures.is_empty(),
        failures,
    })
}

/// The heat map scale when none is given: the largest interior difference (so the ramp spans
/// what there is), at least 1e-7.
pub(super) fn default_heat_scale(s: &DiffStats) -> f32 {
    if s.max_abs_interior.is_finite() {
        s.max_abs_interior.max(1e-7)
    } else {
        1.0
    }
}

/// Builds the report of rendered sides: every pair i < j, B against A.
pub fn build_report(
    scene_name: &str,
    scene: &Scene,
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    renders: &[SideRender],
) -> Result<CompareReport> {
    if renders.len() < 2 {
        return Err(CompareError::TooFewSides(renders.len()));
    }
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(CompareError::Invalid(format!(
            "the tolerance must be a finite number ≥ 0, not {tolerance}"
        )));
    }
    let mut pairs = Vec::new();
    for i in 0..renders.len() {
        for j in i + 1..renders.len() {
            pairs.push(pair_report(
                &renders[i],
                &renders[j],
                tolerance,
                &thresholds,
            )?);
        }
    }
    Ok(CompareReport {
        scene: scene_name.to_string(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        settings: settings.clone(),
        tolerance,
        thresholds,
        sides: renders.iter().map(|r| r.info.clone()).collect(),
        pass: pairs.iter().all(|p| p.pass),
        pairs,
        contact_sheet: None,
        json: None,
    })
}

/// Renders every side (in order; `progress` hears of each before it starts) and builds the
/// report. The first error names its side.
pub fn compare(
    scene_name: &str,
    scene: &Scene,
    sides: &[Side],
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    progress: &mut dyn FnMut(usize, &Side),
) -> Result<(CompareReport, Vec<SideRender>)> {
    if sides.len() < 2 {
        return Err(CompareError::TooFewSides(sides.len()));
    }
    let mut renders = Vec::with_capacity(sides.len());
    for (i, side) in sides.iter().enumerate() {
        progress(i + 1, side);
        renders.push(render_side(i + 1, side, scene, settings)?);
    }
    let report = build_report(scene_name, scene, settings, tolerance, thresholds, &renders)?;
    Ok((report, renders))
}

pub(super) fn side_of(renders: &[SideRender], index: usize) -> &SideRender {
    renders
        .iter()
        .find(|r| r.info.index == index)
        .expect("every pair's sides are among the renders")
}
