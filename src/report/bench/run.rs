//! Running the bench: every runner of a case rendered untimed once, then timed round-robin;
//! the compile measurement; the targets.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::frame::Frame;
use crate::precision::Precision;
use crate::render::{
    Context, DispatchConfig, GpuOptions, Kernel, RecordLayout, Variant, VulkanRenderer,
    VulkanSettings, render_cpu, source_kernel, source_with_record_layout,
};
use crate::report::common::machine::Machine;

use crate::scene::Scene;

use super::process::measure_compile_runs;
use super::*;
use crate::report::common::stats::median;

/// A GLSL compute kernel that follows [`crate::abi`] rendered in one dispatch (one tile
/// covering the image), with its compile and pipeline times.
#[derive(Debug, Clone)]
pub struct OneDispatch {
    /// The records.
    pub render: crate::render::GpuRender,
    /// GLSL → SPIR-V.
    pub compile: Duration,
    /// SPIR-V → pipeline.
    pub pipeline: Duration,
}

/// Compiles `source` (named `name` in errors) like the generated kernels (shaderc, optimised)
/// and renders it over the whole image in one dispatch.
pub fn render_source_once(
    ctx: &Context,
    name: &str,
    source: &str,
    data: &[Vec<u8>],
    width: u32,
    height: u32,
    workgroup: [u32; 2],
) -> Result<OneDispatch> {
    let (kernel, compile, pipeline) = source_kernel(ctx, name, source, data, workgroup)?;
    let render = ctx.render(
        &kernel,
        width,
        height,
        &one_dispatch(width, height),
        &mut |_, _| {},
    )?;
    Ok(OneDispatch {
        render,
        compile,
        pipeline,
    })
}

pub(super) fn one_dispatch(width: u32, height: u32) -> DispatchConfig {
    DispatchConfig {
        tile: [width, height],
        tiles_per_batch: 1,
        in_flight: 1,
        flags: 0,
    }
}

/// The validation layer's warnings and errors recorded by a context.
pub(super) fn problems(ctx: &Context) -> Vec<String> {
    ctx.validation_log()
        .problems()
        .iter()
        .map(|m| m.to_string())
        .collect()
}

/// Primitives (leaves) of a tree.
pub(super) fn leaves(n: &crate::scene::Node) -> usize {
    let kids = n.children();
    if kids.is_empty() {
        1
    } else {
        kids.iter().map(|(_, c)| leaves(c)).sum()
    }
}

/// A runner set up for a case: renders the case's image once. A Vulkan runner (generated or
/// hand-written) is timed with the record a render of a PNG writes ([`RecordLayout::Colour`]),
/// and renders with the full record what the oracle judges ([`Prepared::render_full`]).
pub(super) enum Prepared<'a> {
    Vulkan {
        renderer: &'a VulkanRenderer,
        settings: VulkanSettings,
        compile: Duration,
        pipeline: Duration,
    },
    Cpu,
    Port(CpuPort),
    Hand {
        ctx: &'a Context,
        kernel: std::sync::Arc<Kernel>,
        full: std::sync::Arc<Kernel>,
        dispatch: DispatchConfig,
        compile: Duration,
        pipeline: Duration,
    },
}

pub(super) struct Timed {
    wall: f64,
    gpu: Option<f64>,
    pub(super) frame: Frame,
}

impl Prepared<'_> {
    /// The image as the runner is timed: a Vulkan runner's colour record.
    pub(super) fn render(&self, scene: &Scene, w: u32, h: u32) -> Result<Timed> {
        self.render_as(scene, (w, h), RecordLayout::Colour)
    }

    /// The image with every channel (a Vulkan runner's full record), as the oracle judges it.
    pub(super) fn render_full(&self, scene: &Scene, w: u32, h: u32) -> Result<Timed> {
        self.render_as(scene, (w, h), RecordLayout::Full)
    }

    fn render_as(&self, scene: &Scene, (w, h): (u32, u32), record: RecordLayout) -> Result<Timed> {
        match self {
            Prepared::Vulkan {
                renderer, settings, ..
            } => {
                let settings = VulkanSettings {
                    record,
                    ..*settings
                };
                let r = renderer.render(scene, w, h, &settings, &mut |_, _| {})?;
                Ok(Timed {
                    wall: r.wall.as_secs_f64(),
                    gpu: r.timing.and_then(|t| t.gpu_span_ns).map(|n| n * 1e-9),
                    frame: r.frame,
                })
            }
            Prepared::Cpu => {
                let r = render_cpu(scene, w, h, Precision::F32, &|_| {})?;
                Ok(Timed {
                    wall: r.wall.as_secs_f64(),
                    gpu: None,
                    frame: r.frame,
                })
            }
            Prepared::Port(port) => {
                let start = Instant::now();
                let frame = port.render(w, h);
                Ok(Timed {
                    wall: start.elapsed().as_secs_f64(),
                    gpu: None,
                    frame,
                })
            }
            Prepared::Hand {
                ctx,
                kernel,
                full,
                dispatch,
                ..
            } => {
                let kernel = match record {
                    RecordLayout::Colour => kernel,
                    RecordLayout::Full => full,
                };
                // The path the generated kernels' renders take (VulkanRenderer::render): records
                // decoded straight from the read-back buffers into the frame, so the host work
                // is the same on both sides of the ratio.
                let start = Instant::now();
                let r = ctx.render_frame(kernel, w, h, dispatch, &mut |_, _| {})?;
                Ok(Timed {
                    wall: start.elapsed().as_secs_f64(),
                    gpu: r.timing.gpu_span_ns.map(|n| n * 1e-9),
                    frame: r.frame,
                })
            }
        }
    }

    fn times(&self) -> (Option<f64>, Option<f64>) {
        match self {
            Prepared::Vulkan {
                compile, pipeline, ..
            }
            | Prepared::Hand {
                compile, pipeline, ..
            } => (Some(compile.as_secs_f64()), Some(pipeline.as_secs_f64())),
            Prepared::Cpu | Prepared::Port(_) => (None, None),
        }
    }
}

/// The hand-written baselines of a case: the GLSL kernel (source and scene data) and the CPU
/// port, where the bench has them.
#[derive(Debug, Clone, Default)]
pub(super) struct Baselines {
    pub(super) glsl: Option<(String, Vec<Vec<u8>>)>,
    pub(super) port: Option<CpuPort>,
}

/// The runners of a case, compiled and ready: the Vulkan kernels, the CPU reference and the
/// CPU port (when `spec.cpu`, the port where given), the hand-written kernel (when given).
fn prepare_runners<'a>(
    spec: &BenchSpec,
    renderer: &'a VulkanRenderer,
    name: &str,
    scene: &Scene,
    baselines: Baselines,
) -> Result<Vec<(Runner, Prepared<'a>)>> {
    let mut runners: Vec<(Runner, Prepared)> = Vec::new();
    for (runner, variant) in [
        (Runner::Specialised, Variant::Specialised),
        (Runner::AllFeatures, Variant::AllFeatures),
        (Runner::Naive, Variant::Naive),
    ] {
        let settings = VulkanSettings {
            precision: Precision::F32,
            variant,
            workgroup: spec.workgroup,
            tile: spec.tile,
            record: RecordLayout::Colour,
            ..VulkanSettings::default()
        };
        let (_, compile, pipeline) = renderer.prepare(scene, &settings)?;
        let full = VulkanSettings {
            record: RecordLayout::Full,
            ..settings
        };
        renderer.prepare(scene, &full)?;
        runners.push((
            runner,
            Prepared::Vulkan {
                renderer,
                settings,
                compile,
                pipeline,
            },
        ));
    }
    if spec.cpu {
        runners.push((Runner::Cpu, Prepared::Cpu));
        if let Some(port) = baselines.port {
            runners.push((Runner::CpuPort, Prepared::Port(port)));
        }
    }
    if let Some((source, data)) = baselines.glsl {
        let ctx = renderer.context();
        let label = format!("{name} hand-written kernel");
        let colour = source_with_record_layout(&source, RecordLayout::Colour);
        let (kernel, compile, pipeline) =
            source_kernel(ctx, &label, &colour, &data, spec.workgroup)?;
        let (full, ..) = source_kernel(ctx, &label, &source, &data, spec.workgroup)?;
        let dispatch = VulkanSettings {
            workgroup: spec.workgroup,
            tile: spec.tile,
            ..VulkanSettings::default()
        }
        .dispatch(0);
        runners.push((
            Runner::HandWritten,
            Prepared::Hand {
                ctx,
                kernel,
                full,
                dispatch,
                compile,
                pipeline,
            },
        ));
    }
    Ok(runners)
}

/// Checks that the frame of a runner's timed record (`timed`) is its full record's (`full`)
/// picture, bit for bit: colour, steps and how each ray ended.
pub(super) fn same_picture(full: &Frame, timed: &Frame) -> std::result::Result<(), String> {
    let first = (0..full.len().min(timed.len())).find(|&i| !full.same_pixel(timed, i));
    match first {
        _ if full.len() != timed.len() => Err("the timed frame has another size".into()),
        None => Ok(()),
        Some(i) => Err(format!(
            "the kernel timed (colour record) drew another picture than its full record at \
             pixel ({}, {}): {:?}, {} steps, {:?} against {:?}, {} steps, {:?}",
            i % full.width as usize,
            i / full.width as usize,
            timed.color[i],
            timed.steps[i],
            timed.outcome[i],
            full.color[i],
            full.steps[i],
            full.outcome[i]
        )),
    }
}

/// Measures one case: every runner once untimed, then `repeats` timed renders round-robin,
/// then every runner's picture judged by the oracle.
pub(super) fn measure_case(
    spec: &BenchSpec,
    renderer: &VulkanRenderer,
    name: &str,
    scene: &Scene,
    (w, h): (u32, u32),
    baselines: Baselines,
    progress: &mut dyn FnMut(&str),
) -> Result<Case> {
    let runners = prepare_runners(spec, renderer, name, scene, baselines)?;
    let mut frames: Vec<Option<Frame>> = vec![None; runners.len()];
    let mut samples: Vec<Vec<(f64, Option<f64>)>> = vec![Vec::new(); runners.len()];
    let mut fastest = f64::INFINITY;
    for (i, (runner, p)) in runners.iter().enumerate() {
        progress(&format!("{name}: warm-up {}", runner.name()));
        let full = p.render_full(scene, w, h)?;
        let t = p.render(scene, w, h)?;
        same_picture(&full.frame, &t.frame)
            .map_err(|e| BenchError::Invalid(format!("{name}, {}: {e}", runner.name())))?;
        fastest = fastest.min(t.wall);
        frames[i] = Some(full.frame);
    }
    // Short renders are noisy: repeat until the fastest runner has had MIN_TIMED_S of samples.
    let repeats = spec
        .repeats
        .max(((MIN_TIMED_S / fastest).ceil() as usize).min(MAX_REPEATS));
    // Each round starts with the next runner, so that none always follows the same one (what
    // runs just before a short render shifts its time on a shared CPU device).
    for rep in 0..repeats {
        for k in 0..runners.len() {
            let i = (rep + k) % runners.len();
            let (runner, p) = &runners[i];
            progress(&format!("{name}: {} {}/{repeats}", runner.name(), rep + 1));
            let t = p.render(scene, w, h)?;
            samples[i].push((t.wall, t.gpu));
        }
    }
    let primitives = leaves(&scene.root);
    let judged = oracle_size((w, h), primitives, spec.oracle_width);
    let mut verdicts = judge_runners(scene, &runners, judged, progress, name)?.into_iter();
    let reference = frames[0].take().expect("the specialised kernel rendered");
    let mut runs = Vec::new();
    for (i, (runner, p)) in runners.iter().enumerate() {
        let walls: Vec<f64> = samples[i].iter().map(|s| s.0).collect();
        let m = median(&walls);
        let at_median = samples[i]
            .iter()
            .min_by(|a, b| (a.0 - m).abs().total_cmp(&(b.0 - m).abs()))
            .and_then(|s| s.1);
        let (compile, pipeline) = p.times();
        let not_computed = frames[i].as_ref().unwrap_or(&reference).loop_limited();
        // Pixels not computed at the timed size make the picture wrong too.
        let oracle = verdicts.next().map(|mut j| {
            if not_computed > 0 {
                j.verdict = Verdict::Wrong;
            }
            j
        });
        runs.push(Measurement {
            runner: *runner,
            samples_s: walls,
            median_s: m,
            rays_per_s: f64::from(w) * f64::from(h) / m,
            gpu_s: at_median,
            compile_s: compile,
            pipeline_s: pipeline,
            dispatch: runner.dispatch(spec.tile, spec.workgroup),
            agreement: frames[i].as_ref().map(|f| Agreement::of(f, &reference)),
            oracle,
            not_computed,
        });
    }
    let pixels = reference.len().max(1) as f64;
    let [hit, ..] = reference.outcome_counts();
    let skipped = reference.steps.iter().filter(|&&s| s == 0).count();
    let steps: f64 = reference.steps.iter().map(|&s| f64::from(s)).sum();
    let time = |r| {
        runs.iter()
            .find(|m: &&Measurement| m.runner == r)
            .map(|m| m.median_s)
    };
    let cpu_reference_over_port = time(Runner::Cpu)
        .zip(time(Runner::CpuPort))
        .map(|(a, b)| a / b);
    Ok(Case {
        cpu_reference_over_port,
        name: name.to_string(),
        repeats,
        primitives,
        width: w,
        height: h,
        coverage_percent: 100.0 * hit as f64 / pixels,
        skipped_percent: 100.0 * skipped as f64 / pixels,
        mean_steps: steps / pixels,
        runs,
    })
}

/// The seed scene as no cache has seen it: its step limit raised by `nonce` (1 to
/// [`COMPILE_NONCES`]), which no ray of the seed reaches (it takes at most a few hundred
/// steps fewer), so the picture is the seed's while the kernel's loop bound — a constant in its
/// code — is new to every cache keyed on the code: the driver's own (Mesa's shader cache, which
/// keys the translated shader, would otherwise hand back the seed's compile from the runs before
/// and hide the driver's deferred compile), ours, shaderc's.
pub fn seed_new_to_every_cache(nonce: u32) -> Scene {
    new_to_every_cache(Scene::seed(), nonce)
}

/// `scene` with its step limit raised by `nonce` as [`seed_new_to_every_cache`] raises the seed's.
fn new_to_every_cache(mut scene: Scene, nonce: u32) -> Scene {
    scene.settings.max_steps += nonce.clamp(1, COMPILE_NONCES);
    scene
}

/// [`new_to_every_cache`] for a scene whose kernel may march nothing (a scaled scene's spheres
/// are intersected exactly, and a step limit no loop uses leaves no trace in the driver's
/// code): its background's red also raised by `nonce` units of 2⁻²² (at most ~0.001, under
/// half a step of an 8-bit image), a constant every kernel with a missed ray uses.
fn new_to_every_cache_anyhow(scene: Scene, nonce: u32) -> Scene {
    let mut scene = new_to_every_cache(scene, nonce);
    let nudge = f64::from(nonce.clamp(1, COMPILE_NONCES)) * (-22f64).exp2();
    match &mut scene.background {
        crate::scene::Background::Color(c) => c.x += nudge,
        crate::scene::Background::Gradient { top, .. } => top.x += nudge,
    }
    scene
}

/// How many step limits [`seed_new_to_every_cache`] draws from: two bench runs on one machine
/// meet the same driver cache entry once in this many.
pub const COMPILE_NONCES: u32 = 4096;

/// A nonce for [`seed_new_to_every_cache`] from the clock and the process id.
fn compile_nonce() -> u32 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos() ^ (d.as_secs() as u32));
    let mixed =
        crate::fnv::fnv1a(&[nanos.to_le_bytes(), std::process::id().to_le_bytes()].concat());
    1 + (mixed % u64::from(COMPILE_NONCES)) as u32
}

/// The nonce of run `k` of a compile measurement whose first run has `nonce` (1 to
/// [`COMPILE_NONCES`]): the next ones in turn, so no two runs of a bench share a kernel.
fn run_nonce(nonce: u32, k: u32) -> u32 {
    1 + (nonce.clamp(1, COMPILE_NONCES) - 1 + k) % COMPILE_NONCES
}

/// Runs the benchmark. `cache_dir` is an empty folder the compile measurement fills (the
/// caller removes it), in `render` processes of `process`; `progress` hears what is being
/// measured.
pub fn run(
    spec: &BenchSpec,
    (process, cache_dir): (&RenderProcess, &Path),
    progress: &mut dyn FnMut(&str),
) -> Result<BenchReport> {
    spec.validate()?;
    let start = Instant::now();
    let machine_before = Machine::now();
    // The hand-written kernels of the large scenes run for long in one dispatch.
    let gpu = GpuOptions {
        fence_timeout: spec.gpu.fence_timeout.max(Duration::from_secs(600)),
        ..spec.gpu.clone()
    };
    let renderer = VulkanRenderer::new(&gpu)?;
    let device = renderer.context().info().clone();
    let mut cases = Vec::new();
    if let Some(size) = spec.seed_size {
        cases.push(measure_case(
            spec,
            &renderer,
            "seed",
            &Scene::seed(),
            size,
            Baselines {
                glsl: Some((OPTIMISED_SEED.to_string(), Vec::new())),
                port: Some(CpuPort::Seed),
            },
            progress,
        )?);
    }
    for &n in &spec.primitives {
        let scene = scaled_scene(n).expect("validated");
        cases.push(measure_case(
            spec,
            &renderer,
            &format!("scaled-{n}"),
            &scene,
            spec.scaled_size,
            Baselines {
                glsl: baseline_spheres(n),
                port: CpuPort::spheres(n),
            },
            progress,
        )?);
    }
    let mut validation_problems = problems(renderer.context());
    drop(renderer);
    let nonce = compile_nonce();
    let compile = match spec.seed_size {
        Some(size) => Some({
            progress("compile: cold and warm caches");
            let seed_of = |k| seed_new_to_every_cache(run_nonce(nonce, k));
            let seed = ("seed", &seed_of as &dyn Fn(u32) -> Scene);
            let at = (cache_dir, device.index);
            let found = &mut validation_problems;
            measure_compile_runs(spec, process, at, seed, size, found)?
        }),
        None => None,
    };
    // The warm target holds at every size of scene: measured on the largest scaled scene (a
    // wall, intersected exactly) and on a floor grid of as many spheres (culled by its BVH
    // and cell lists) too.
    let mut compile_scaled = Vec::new();
    if let Some(&n) = spec.primitives.iter().max() {
        let scenes = [
            (format!("scaled-{n}"), scaled_scene(n)),
            (format!("floor-grid-{n}"), floor_grid_scene(n)),
        ];
        for (name, scene) in scenes {
            progress(&format!("compile: cold and warm caches, {name}"));
            let scene = scene.expect("validated");
            let scene_of = |k| new_to_every_cache_anyhow(scene.clone(), run_nonce(nonce, k));
            let scene = (name.as_str(), &scene_of as &dyn Fn(u32) -> Scene);
            let found = &mut validation_problems;
            compile_scaled.push(measure_compile_runs(
                spec,
                process,
                (cache_dir, device.index),
                scene,
                spec.scaled_size,
                found,
            )?);
        }
    }
    let mut machine = machine_before;
    machine.load_after = Machine::now().load_before;
    let mut report = BenchReport {
        machine,
        device,
        repeats: spec.repeats,
        workgroup: spec.workgroup,
        tile: spec.tile,
        cases,
        compile,
        compile_scaled,
        targets: Vec::new(),
        wall_s: 0.0,
        validation_problems,
    };
    report.targets = report.check_targets();
    report.wall_s = start.elapsed().as_secs_f64();
    Ok(report)
}
