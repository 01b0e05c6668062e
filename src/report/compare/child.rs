//! Sides rendered in a child process (`icd:` and `env:` sides): the job the parent writes, the
//! child's run of it (`sdfmarch compare --child-job FILE`), and the parent's check of what came
//! back (the frame, its description, the environment the child saw).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::{Deserialize, Serialize};

use crate::scene::Scene;

use super::*;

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
    /// Probe the device's builtins instead of rendering (`--explain`).
    #[serde(default)]
    probe: bool,
}

/// What a child writes beside the frame.
#[derive(Debug, Serialize, Deserialize)]
pub(super) struct ChildResult {
    info: SideInfo,
    /// The job's variables as the child saw them (`None` when unset).
    env_seen: Vec<(String, Option<String>)>,
}

/// The builtins `--explain` swaps, from a probe of a device.
pub(super) fn builtin_precision(ctx: &crate::render::Context) -> Result<Vec<BuiltinPrecision>> {
    let p = crate::report::probe::probe(ctx, &mut |_| {})
        .map_err(|e| CompareError::Render(e.to_string()))?;
    Ok(["sin", "cos", "pow"]
        .into_iter()
        .filter_map(|b| {
            Some(BuiltinPrecision {
                builtin: b.to_string(),
                max_abs: p.max_abs(b)?,
                max_ulps: p.max_ulps(b)?,
            })
        })
        .collect())
}

/// Probes a Vulkan side's device in this process.
pub(super) fn probe_here(side: &Side, settings: &CompareSettings) -> Result<Vec<BuiltinPrecision>> {
    let selector = match &side.target {
        Target::Vulkan { device } => device
            .as_deref()
            .map(str::parse::<crate::render::DeviceSelector>)
            .transpose()
            .map_err(CompareError::Render)?,
        _ => return Ok(Vec::new()),
    };
    let ctx = crate::render::Context::new(&crate::render::GpuOptions {
        device: selector,
        validation: settings.validation,
        ..crate::render::GpuOptions::default()
    })
    .map_err(|e| CompareError::Render(format!("opening the Vulkan device: {e}")))?;
    let out = builtin_precision(&ctx);
    drop(crate::render::teardown(ctx));
    out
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
    let mut render = if job.probe {
        let mut r = SideRender::from_frame(job.index, &side.label, crate::frame::Frame::new(0, 0));
        r.info.builtins = probe_here(&side, &job.settings)?;
        r
    } else {
        render_here(job.index, &side, &scene, &job.settings).map_err(CompareError::Render)?
    };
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
    run_in_child(index, side, scene, settings, false)
}

/// Probes a side's builtins in a child process with its environment.
pub(super) fn probe_in_child(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<Vec<BuiltinPrecision>, String> {
    run_in_child(index, side, scene, settings, true).map(|r| r.info.builtins)
}

/// Runs a side's job (a render, or a probe when `probe`) in a child process.
fn run_in_child(
    index: usize,
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
    probe: bool,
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
        probe,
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
    let expected = if probe {
        (0, 0)
    } else {
        (settings.width, settings.height)
    };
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
    if (frame.width, frame.height) != expected {
        return Err(format!(
            "the child rendered {}x{}, not {}x{}",
            frame.width, frame.height, expected.0, expected.1
        ));
    }
    let mut info = result.info;
    info.label = side.label.clone();
    info.spec = side.spec.clone();
    info.env = env;
    Ok(SideRender { frame, info })
}
