//! Running the sweep: the configurations the device accepts, timed renders of each, the
//! image check, the ranking and the overhead fit.

use std::collections::BTreeSet;
use std::sync::Arc;
use std::time::Duration;

use crate::frame::Frame;
use crate::precision::Precision;
use crate::render::tuning::TuningKey;
use crate::render::{
    self, Context, DeviceInfo, GpuError, Kernel, RecordLayout, RenderError, VulkanRenderer,
    VulkanSettings,
};
use crate::scene::Scene;

use super::*;

/// The configuration `render` uses without flags: [`VulkanSettings::default`]'s workgroup and
/// tile, the tile clamped to the image (as every render clamps it).
pub fn default_configuration(width: u32, height: u32) -> Configuration {
    let d = VulkanSettings::default();
    Configuration {
        workgroup: d.workgroup,
        tile: [d.tile[0].min(width), d.tile[1].min(height)],
    }
}

/// The workgroup sizes swept by default, from 1×1 up to the device's limits, square and not:
/// 1×1, 4×4, 8×4, 8×8, 16×8, 16×16, 32×8, 64×1, 32×32, 256×1 and the widest row the device
/// allows (`min(maxComputeWorkGroupSize[0], maxComputeWorkGroupInvocations)`×1, 1024×1 on
/// lavapipe), keeping those the device accepts.
pub fn default_workgroups(info: &DeviceInfo) -> Vec<[u32; 2]> {
    let widest = info.max_compute_work_group_size[0].min(info.max_compute_work_group_invocations);
    let mut out: Vec<[u32; 2]> = Vec::new();
    for wg in [
        [1, 1],
        [4, 4],
        [8, 4],
        [8, 8],
        [16, 8],
        [16, 16],
        [32, 8],
        [64, 1],
        [32, 32],
        [256, 1],
        [widest, 1],
    ] {
        if render::validate_workgroup(info, wg).is_ok() && !out.contains(&wg) {
            out.push(wg);
        }
    }
    out
}

/// The tile sizes swept by default: squares from 64×64 doubling while they fit the image, then
/// the whole image (only the whole image when it is narrower or shorter than 64).
pub fn default_tiles(width: u32, height: u32) -> Vec<[u32; 2]> {
    let mut out = Vec::new();
    let mut s = 64u32;
    while s <= width && s <= height {
        if [s, s] != [width, height] {
            out.push([s, s]);
        }
        s = match s.checked_mul(2) {
            Some(n) => n,
            None => break,
        };
    }
    out.push([width, height]);
    out
}

pub(super) fn dedup(list: &[[u32; 2]]) -> Vec<[u32; 2]> {
    let mut out: Vec<[u32; 2]> = Vec::with_capacity(list.len());
    for &v in list {
        if !out.contains(&v) {
            out.push(v);
        }
    }
    out
}

/// Checks a sweep against the device and the image, without creating any Vulkan object, and
/// returns its configurations: the grid (workgroup-major, duplicates dropped), then the
/// default configuration when it is not on the grid.
pub fn configurations(ctx: &Context, spec: &ProfileSpec) -> Result<Vec<Configuration>> {
    let info = ctx.info();
    let (w, h) = (spec.width, spec.height);
    if w == 0 || h == 0 {
        return Err(GpuError::InvalidDispatch(format!(
            "image size {w}×{h}: width and height must be at least 1"
        ))
        .into());
    }
    if spec.workgroups.is_empty() {
        return Err(ProfileError::Invalid("no workgroup sizes to sweep".into()));
    }
    if spec.tiles.is_empty() {
        return Err(ProfileError::Invalid("no tile sizes to sweep".into()));
    }
    if spec.repeats == 0 {
        return Err(ProfileError::Invalid(
            "repeats must be at least 1 (a configuration needs a timed render)".into(),
        ));
    }
    if spec.precision == Precision::F64 && !info.shader_float64 {
        return Err(RenderError::Unsupported {
            device: info.name.clone(),
            what: "f64 needs shaderFloat64, which this device lacks (use --precision f32)".into(),
        }
        .into());
    }
    let workgroups = dedup(&spec.workgroups);
    let tiles = dedup(&spec.tiles);
    for &wg in &workgroups {
        render::validate_workgroup(info, wg)?;
    }
    for &tile in &tiles {
        if tile[0] == 0 || tile[1] == 0 {
            return Err(GpuError::InvalidTile {
                tile,
                reason: "width and height must be at least 1".into(),
            }
            .into());
        }
        if tile[0] > w || tile[1] > h {
            return Err(ProfileError::TileLargerThanImage {
                tile,
                width: w,
                height: h,
            });
        }
    }
    let mut out = Vec::with_capacity(workgroups.len() * tiles.len() + 1);
    for &workgroup in &workgroups {
        for &tile in &tiles {
            out.push(Configuration { workgroup, tile });
        }
    }
    let default = default_configuration(w, h);
    if !out.contains(&default) {
        out.push(default);
    }
    for c in &out {
        ctx.plan(w, h, c.workgroup, &spec.dispatch(c.tile, 0))?;
    }
    Ok(out)
}

/// Pixels whose colour, steps or outcome differ bit-wise (all of them when the sizes differ):
/// what the record the sweep times holds ([`RecordLayout::Colour`]).
pub fn differing_pixels(a: &Frame, b: &Frame) -> usize {
    if a.len() != b.len() {
        return a.len().max(b.len());
    }
    (0..a.len()).filter(|&i| !a.same_pixel(b, i)).count()
}

/// Runs the sweep. Everything is validated first ([`configurations`]); then the kernels are
/// built (one pipeline per workgroup), the default configuration renders first (its first
/// render is the reference image), every configuration is warmed up, and the timed renders go
/// round-robin. `observe` sees every render as it finishes.
pub fn run(
    renderer: &VulkanRenderer,
    scene: &Scene,
    scene_name: &str,
    spec: &ProfileSpec,
    observe: &mut dyn FnMut(&Observation<'_>),
) -> Result<Profile> {
    let ctx = renderer.context();
    let configs = configurations(ctx, spec)?;
    let load_before = crate::report::common::machine::load_average();
    let (w, h) = (spec.width, spec.height);
    let default = default_configuration(w, h);
    let default_index = configs
        .iter()
        .position(|c| *c == default)
        .expect("configurations() always includes the default");
    let grid_workgroups = dedup(&spec.workgroups);
    let grid_tiles = dedup(&spec.tiles);

    // One kernel per workgroup.
    let (workgroups, kernels, pipelines, compile) =
        prepare_kernels(renderer, scene, spec, &configs)?;
    let kernel_of = |c: &Configuration| {
        let i = workgroups
            .iter()
            .position(|&wg| wg == c.workgroup)
            .expect("a kernel per workgroup");
        kernels[i].clone()
    };
    let flags = render::runtime_flags(scene);

    // The default renders first in each pass, so its first render is the reference.
    let mut order: Vec<usize> = vec![default_index];
    order.extend((0..configs.len()).filter(|&i| i != default_index));
    let total = configs.len() * (spec.warmup + spec.repeats) as usize;
    let mut done = 0usize;
    let mut reference: Option<Frame> = None;
    let mut samples = vec![Samples::default(); configs.len()];
    for pass in 0..spec.warmup + spec.repeats {
        let timed = pass >= spec.warmup;
        for &i in &order {
            let c = configs[i];
            let kernel = kernel_of(&c);
            let dispatch = spec.dispatch(c.tile, flags);
            let r = ctx.render_frame(&kernel, w, h, &dispatch, &mut |_, _| {})?;
            drop(kernel);
            let reference = reference.get_or_insert_with(|| r.frame.clone());
            let s = &mut samples[i];
            s.differing = s.differing.max(differing_pixels(reference, &r.frame));
            s.loop_limited = s.loop_limited.max(r.frame.loop_limited());
            s.tiles = r.timing.tiles;
            s.batches = r.timing.batches;
            if timed {
                s.wall.push(r.timing.wall.as_secs_f64() * 1e9);
                if let (Some(span), Some(sum)) = (r.timing.gpu_span_ns, r.timing.gpu_sum_ns) {
                    s.gpu.push(span);
                    s.kernel.push(sum);
                }
            }
            done += 1;
            observe(&Observation {
                config: c,
                timed,
                render: &r,
                done,
                total,
            });
        }
    }
    drop(kernels);

    let timestamps = samples.iter().all(|s| s.gpu.len() == s.wall.len());
    let rank_by = if timestamps {
        spec.rank_by
    } else {
        RankBy::Wall
    };
    let pixels = f64::from(w) * f64::from(h);
    let mut entries: Vec<Entry> = configs
        .iter()
        .zip(&samples)
        .map(|(&config, s)| {
            let mut e = entry(config, s, pixels, timestamps);
            e.on_grid =
                grid_workgroups.contains(&config.workgroup) && grid_tiles.contains(&config.tile);
            e.is_default = config == default;
            e
        })
        .collect();
    rank(&mut entries, default_index, rank_by);
    let overhead_wall = overhead_fit(&entries, |e| Some(e.wall.median_ns));
    let overhead_gpu = overhead_fit(&entries, |e| e.gpu.as_ref().map(|g| g.median_ns));
    let gpu_idle_per_dispatch_ns = gpu_idle_per_dispatch(&entries);
    let info = ctx.info();
    Ok(Profile {
        scene: scene_name.to_string(),
        width: w,
        height: h,
        key: TuningKey::new(info, scene, w, h, spec.precision, spec.variant),
        device: info.clone(),
        timestamps,
        warmup: spec.warmup,
        repeats: spec.repeats,
        tiles_per_batch: spec.tiles_per_batch,
        in_flight: spec.in_flight,
        rank_by,
        compile_ms: compile.as_secs_f64() * 1e3,
        pipelines,
        workgroups: grid_workgroups,
        tiles: grid_tiles,
        entries,
        overhead_wall,
        overhead_gpu,
        gpu_idle_per_dispatch_ns,
        load_average: load_before
            .zip(crate::report::common::machine::load_average())
            .map(|(a, b)| [a, b]),
        host_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
    })
}

pub(super) fn rank_metric(e: &Entry, rank_by: RankBy) -> f64 {
    match (rank_by, &e.gpu) {
        (RankBy::Gpu, Some(g)) => g.median_ns,
        _ => e.wall.median_ns,
    }
}

/// The per-workgroup regressions of a time on the number of dispatches, and their median.
pub(super) fn overhead_fit(
    entries: &[Entry],
    time: impl Fn(&Entry) -> Option<f64>,
) -> Option<OverheadFit> {
    let groups: BTreeSet<[u32; 2]> = entries
        .iter()
        .filter(|e| e.on_grid)
        .map(|e| e.config.workgroup)
        .collect();
    let mut per_workgroup = Vec::new();
    for workgroup in groups {
        let pts: Vec<(f64, f64)> = entries
            .iter()
            .filter(|e| e.on_grid && e.config.workgroup == workgroup)
            .filter_map(|e| time(e).map(|t| (e.tiles as f64, t)))
            .collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
        if pts.len() < 2 || sxx == 0.0 {
            continue;
        }
        let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
        let syy: f64 = pts.iter().map(|p| (p.1 - my).powi(2)).sum();
        let slope = sxy / sxx;
        per_workgroup.push(WorkgroupSlope {
            workgroup,
            ns_per_dispatch: slope,
            intercept_ns: my - slope * mx,
            r_squared: if syy > 0.0 {
                sxy * sxy / (sxx * syy)
            } else {
                1.0
            },
            points: pts.len(),
        });
    }
    if per_workgroup.is_empty() {
        return None;
    }
    let slopes: Vec<f64> = per_workgroup.iter().map(|s| s.ns_per_dispatch).collect();
    Some(OverheadFit {
        ns_per_dispatch: Stats::of(&slopes).median_ns,
        per_workgroup,
    })
}

#[derive(Default, Clone)]
pub(super) struct Samples {
    gpu: Vec<f64>,
    kernel: Vec<f64>,
    wall: Vec<f64>,
    tiles: usize,
    batches: usize,
    differing: usize,
    loop_limited: usize,
}

/// The pipeline of the scene's kernel for each workgroup of the configurations: the workgroups,
/// their kernels and pipeline times, and the compile time.
#[allow(clippy::type_complexity)]
fn prepare_kernels(
    renderer: &VulkanRenderer,
    scene: &Scene,
    spec: &ProfileSpec,
    configs: &[Configuration],
) -> Result<(Vec<[u32; 2]>, Vec<Arc<Kernel>>, Vec<PipelineTime>, Duration)> {
    let mut workgroups: Vec<[u32; 2]> = Vec::new();
    for c in configs {
        if !workgroups.contains(&c.workgroup) {
            workgroups.push(c.workgroup);
        }
    }
    let mut kernels: Vec<Arc<Kernel>> = Vec::with_capacity(workgroups.len());
    let mut pipelines = Vec::with_capacity(workgroups.len());
    let mut compile = Duration::ZERO;
    for &workgroup in &workgroups {
        // The record a render of a PNG writes (the render the tuning cache serves most).
        let settings = VulkanSettings {
            precision: spec.precision,
            variant: spec.variant,
            workgroup,
            record: RecordLayout::Colour,
            ..VulkanSettings::default()
        };
        let (kernel, c, p) = renderer.prepare(scene, &settings)?;
        compile += c;
        pipelines.push(PipelineTime {
            workgroup,
            pipeline_ms: p.as_secs_f64() * 1e3,
        });
        kernels.push(kernel);
    }
    Ok((workgroups, kernels, pipelines, compile))
}

/// The entry of a configuration from its samples (`on_grid` and `is_default` left false).
fn entry(config: Configuration, s: &Samples, pixels: f64, timestamps: bool) -> Entry {
    let wall = Stats::of(&s.wall);
    let gpu = timestamps.then(|| Stats::of(&s.gpu));
    let kernel = timestamps.then(|| Stats::of(&s.kernel));
    let n = s.tiles as f64;
    let host = kernel.as_ref().map(|k| (wall.median_ns - k.median_ns) / n);
    let gap = match (&gpu, &kernel) {
        (Some(g), Some(k)) => Some((g.median_ns - k.median_ns).max(0.0) / n),
        _ => None,
    };
    Entry {
        config,
        tiles: s.tiles,
        batches: s.batches,
        on_grid: false,
        is_default: false,
        gpu_rays_per_s: gpu.as_ref().map(|g| pixels / (g.median_ns * 1e-9)),
        wall_rays_per_s: pixels / (wall.median_ns * 1e-9),
        gpu,
        kernel,
        wall,
        host_overhead_per_dispatch_ns: host,
        gpu_gap_per_dispatch_ns: gap,
        speedup: 1.0,
        speedup_wall: 1.0,
        differing_pixels: s.differing,
        loop_limited_pixels: s.loop_limited,
    }
}

/// The speedups against the default configuration (`entries[default_index]`), and the entries
/// ranked by `rank_by`, fastest first.
fn rank(entries: &mut [Entry], default_index: usize, rank_by: RankBy) {
    let metric = |e: &Entry| rank_metric(e, rank_by);
    let base = metric(&entries[default_index]);
    let base_wall = entries[default_index].wall.median_ns;
    for e in entries.iter_mut() {
        e.speedup = base / metric(e);
        e.speedup_wall = base_wall / e.wall.median_ns;
    }
    entries.sort_by(|a, b| {
        metric(a)
            .total_cmp(&metric(b))
            .then_with(|| a.config.cmp(&b.config))
    });
}

/// The median GPU idle time between dispatches over the configurations of several tiles.
fn gpu_idle_per_dispatch(entries: &[Entry]) -> Option<f64> {
    let gaps: Vec<f64> = entries
        .iter()
        .filter(|e| e.tiles > 1)
        .filter_map(|e| e.gpu_gap_per_dispatch_ns)
        .collect();
    (!gaps.is_empty()).then(|| Stats::of(&gaps).median_ns)
}
