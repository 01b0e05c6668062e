//! Running a study: the converged CPU reference (cached), the configurations' renders and
//! timings, their errors and the Pareto front.

use std::ffi::OsString;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::files::sealed::{self, Loaded};
use crate::frame::codec;
use crate::frame::diff;
use crate::frame::{Frame, Outcome};
use crate::precision::Precision;
use crate::render::{VulkanRenderer, render_cpu};
use crate::scene::Scene;

use super::*;
use crate::report::common::stats::median;

/// The cache folder: `$SDFMARCH_CACHE_DIR` when set, else `$XDG_CACHE_HOME/sdfmarch`, else
/// `~/.cache/sdfmarch`; `None` when none of these can be formed.
pub fn cache_dir() -> Option<PathBuf> {
    crate::render::tuning::cache_dir().ok()
}

/// [`cache_dir`] with the environment given as a lookup (for tests): the rules of
/// [`crate::render::tuning::cache_dir_from`].
pub fn cache_dir_from(env: impl Fn(&str) -> Option<OsString>) -> Option<PathBuf> {
    crate::render::tuning::cache_dir_from(
        env(crate::render::tuning::CACHE_DIR_ENV),
        env("XDG_CACHE_HOME"),
        env("HOME"),
    )
    .ok()
}

/// The file of a cached reference in a cache folder.
pub fn reference_cache_path(dir: &Path, key: &str) -> PathBuf {
    dir.join(format!("tradeoff-reference-{key}.bin"))
}

/// Renders the reference (CPU, f64) without the cache; a scene the CPU reference refuses (not
/// valid, or not as configured) is [`TradeoffError::Render`] of the configuration `reference`.
pub fn render_reference(
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &ReferenceSettings,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Frame> {
    render_cpu(
        &settings.scene(scene),
        width,
        height,
        Precision::F64,
        progress,
    )
    .map(|r| r.frame)
    .map_err(|e| TradeoffError::Render {
        label: "reference".into(),
        source: Box::new(e),
    })
}

/// The reference of a scene at a size: read from `cache_dir` when cached there, else rendered
/// ([`render_reference`]) and written there, in the binary frame format
/// ([`crate::frame::codec`]) sealed under its key ([`crate::files::sealed`]: the scene's
/// SHA-256, the size and the reference settings) in a file named after it
/// ([`reference_cache_path`]). A missing, unreadable, damaged or another key's file is
/// recomputed and overwritten; a cache that cannot be written is no error (`cached_to: None`).
pub fn reference(
    scene: &Scene,
    width: u32,
    height: u32,
    settings: &ReferenceSettings,
    cache_dir: Option<&Path>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(Frame, ReferenceSource)> {
    settings.validate()?;
    let key = settings.cache_key(scene, width, height);
    let seal = sealed::key(&[
        b"sdfmarch tradeoff reference",
        key.as_bytes(),
        &scene.content_key(),
    ]);
    let path = cache_dir.map(|d| reference_cache_path(d, &key));
    if let Some(p) = &path
        && let Some(frame) = cached_frame(p, &seal, width, height)
    {
        return Ok((frame, ReferenceSource::Cached(p.clone())));
    }
    let start = Instant::now();
    let frame = render_reference(scene, width, height, settings, progress)?;
    let seconds = start.elapsed().as_secs_f64();
    let cached_to = path.filter(|p| store_frame(p, &seal, &frame));
    Ok((frame, ReferenceSource::Computed { seconds, cached_to }))
}

/// Largest cached reference read (a 65536² frame is far larger; references are small).
const MAX_REFERENCE_BYTES: u64 = 4 << 30;

/// A cached reference frame of a size sealed under `seal`; a damaged file or one of another
/// size is removed.
pub(super) fn cached_frame(p: &Path, seal: &[u8; 32], width: u32, height: u32) -> Option<Frame> {
    match sealed::read(p, seal, MAX_REFERENCE_BYTES) {
        Loaded::Valid(bytes) => {
            if let Ok(frame) = codec::decode(&bytes)
                && frame.width == width
                && frame.height == height
            {
                return Some(frame);
            }
            let _ = std::fs::remove_file(p);
        }
        Loaded::Damaged(_) => {
            let _ = std::fs::remove_file(p);
        }
        Loaded::Missing | Loaded::Unusable(_) => {}
    }
    None
}

/// Writes a reference frame sealed under `seal`, creating the folder; false when it cannot
/// (a cache that cannot be written is no error).
pub(super) fn store_frame(p: &Path, seal: &[u8; 32], frame: &Frame) -> bool {
    let dir = p.parent().unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir).is_ok() && sealed::write(p, seal, &codec::encode(frame)).is_ok()
}

/// Compares a frame with the reference; `boundary` is the reference's [`boundary_mask`] and
/// `tolerance` the wrong-pixel threshold on the max abs linear RGB difference.
pub fn errors(
    reference: &Frame,
    frame: &Frame,
    boundary: &[bool],
    tolerance: f32,
) -> Result<Errors> {
    let d = diff::diff(reference, frame, tolerance)?;
    let holes = (0..reference.len())
        .filter(|&i| reference.is_hit(i) && !frame.is_hit(i))
        .count();
    let wrong = d.flips + d.interior_differ;
    Ok(Errors {
        rmse: d.rmse,
        max_abs: d.max_abs,
        wrong,
        wrong_percent: d.percent(wrong),
        holes,
        hole_percent: d.percent(holes),
        mean_steps: frame.mean_steps(),
        out_of_steps: frame.outcome_counts()[Outcome::MaxSteps as usize],
        split: split(reference, frame, boundary, tolerance),
    })
}

/// True when `a` dominates `b` in (time, error): at least as fast and at least as accurate, and
/// strictly better in one of the two.
pub fn dominates(a: (f64, f64), b: (f64, f64)) -> bool {
    a.0 <= b.0 && a.1 <= b.1 && (a.0 < b.0 || a.1 < b.1)
}

/// The Pareto front of (time, error) points: `true` for each point that no other point
/// dominates ([`dominates`]). Equal points are both on the front or both off it.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&p| !points.iter().any(|&q| dominates(q, p)))
        .collect()
}

/// Runs a study: the reference (cached), then every configuration of the sweep on the renderer's
/// device. `name` names the scene in the report.
pub fn run(
    renderer: &VulkanRenderer,
    scene: &Scene,
    name: &str,
    sweep: &Sweep,
    options: &Options,
    progress: &(dyn Fn(Stage) + Sync),
) -> Result<Tradeoff> {
    sweep.validate()?;
    options.validate()?;
    let info = renderer.context().info().clone();
    let baseline = Config::of_scene(scene);
    let mut notes = Vec::new();
    let mut configs = sweep.configurations(&baseline);
    if !info.shader_float64 && configs.iter().any(|c| c.precision == Precision::F64) {
        configs.retain(|c| c.precision != Precision::F64);
        notes.push(format!(
            "f64 configurations skipped: '{}' lacks shaderFloat64",
            info.name
        ));
    }
    let scenes = configured_scenes(scene, &configs, &baseline)?;

    let (w, h) = (options.width, options.height);
    let (reference, source) = reference_of(scene, options, &|r| {
        progress(Stage::Reference(r as usize, h as usize))
    })?;
    let (hits, ref_out) = reference_counts(&reference);
    if ref_out > 0 {
        notes.push(format!(
            "the reference ran out of steps at {ref_out} pixels: raise --reference-steps"
        ));
    }
    let boundary = boundary_mask(scene, &reference);
    let ref_info = ReferenceInfo {
        kind: options.against,
        settings: options.reference.clone(),
        key: match options.against {
            Reference::Oracle => oracle_cache_key(scene, w, h),
            Reference::Converged => options.reference.cache_key(scene, w, h),
        },
        source,
        hits,
        out_of_steps: ref_out,
        mean_steps: reference.mean_steps(),
        boundary_pixels: boundary.iter().filter(|&&b| b).count(),
    };

    let render = |i: usize| -> Result<(Frame, f64)> {
        let c = &configs[i];
        let settings = c.vulkan_settings(&options.dispatch);
        let r = renderer
            .render(&scenes[i], w, h, &settings, &mut |_, _| {})
            .map_err(|source| TradeoffError::Render {
                label: c.label(&baseline),
                source: Box::new(source),
            })?;
        let ns = r
            .timing
            .as_ref()
            .and_then(|t| t.gpu_sum_ns)
            .ok_or_else(|| TradeoffError::NoTimestamps {
                device: info.name.clone(),
            })?;
        Ok((r.frame, ns * 1e-6))
    };

    let n = configs.len();
    let mut errs = Vec::with_capacity(n);
    for i in 0..n {
        progress(Stage::Compile(i, n));
        let (frame, _) = render(i)?;
        errs.push(errors(&reference, &frame, &boundary, options.tolerance)?);
    }
    progress(Stage::Compile(n, n));
    let mut runs = vec![Vec::with_capacity(options.repeats); n];
    for round in 0..options.repeats {
        for (i, r) in runs.iter_mut().enumerate() {
            progress(Stage::Timing(round * n + i, options.repeats * n));
            r.push(render(i)?.1);
        }
    }
    progress(Stage::Timing(options.repeats * n, options.repeats * n));

    let mut points: Vec<Point> = configs
        .into_iter()
        .zip(errs)
        .zip(runs)
        .map(|((config, errors), gpu_ms_runs)| Point {
            label: config.label(&baseline),
            baseline: config == baseline,
            gpu_ms: median(&gpu_ms_runs),
            gpu_ms_runs,
            errors,
            pareto: false,
            config,
        })
        .collect();
    mark_pareto(&mut points, options.metric);
    points.sort_by(|a, b| a.gpu_ms.total_cmp(&b.gpu_ms));
    Ok(Tradeoff {
        scene: name.into(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        width: w,
        height: h,
        device: info.clone(),
        timer: "tile_timestamp_sum".into(),
        repeats: options.repeats,
        tolerance: options.tolerance,
        metric: options.metric,
        reference: ref_info,
        sweep: sweep.clone(),
        notes,
        points,
    })
}

/// The scene of each configuration, validated (a configuration the scene cannot take is an
/// error naming it).
fn configured_scenes(scene: &Scene, configs: &[Config], baseline: &Config) -> Result<Vec<Scene>> {
    configs
        .iter()
        .map(|c| {
            let s = c.apply(scene);
            s.validate()
                .map_err(|source| TradeoffError::InvalidConfig {
                    label: c.label(baseline),
                    source: Box::new(source),
                })?;
            Ok(s)
        })
        .collect()
}

/// Sets [`Point::pareto`] from (GPU time, metric).
pub fn mark_pareto(points: &mut [Point], metric: Metric) {
    let xy: Vec<(f64, f64)> = points
        .iter()
        .map(|p| (p.gpu_ms, metric.of(&p.errors)))
        .collect();
    for (p, on) in points.iter_mut().zip(pareto_front(&xy)) {
        p.pareto = on;
    }
}
