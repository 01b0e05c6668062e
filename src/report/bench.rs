//! The `bench` report: rays per second of the Vulkan backend (specialised and all-features
//! kernels), the CPU reference and a hand-written baseline kernel, measured in one run on one
//! machine, for the seed scene and for scenes of growing primitive count at equal screen coverage
//! ([`scaled_scene`]); compile times and the render after a cold start with warm caches.
//!
//! Each case renders every runner once untimed (compilation, pipeline creation, first touch of
//! memory), then times `repeats` renders round-robin over the runners, so a drift of the machine
//! spreads over all of them; a runner's time is the median host wall time of its renders, with
//! the kernel ready (compilation is reported on its own, [`CompileReport`]). The Vulkan runners
//! go through [`VulkanRenderer::render`] (tiles, the scene's culling); the hand-written kernels
//! (`shaders/baseline_seed.comp`, `shaders/baseline_spheres.comp`) are dispatched over the whole
//! image in one go. Every runner's image is compared with the specialised kernel's, so the
//! ratios compare renders of the same picture ([`Agreement`]).
//!
//! Ratios are taken within the run; [`BenchReport::targets`] checks the project's targets
//! (specialised ≥ 1.0× hand-written, Vulkan ≥ 2× CPU, specialised ≥ 1.2× all-features on a
//! sphere-only scene, 4096 primitives ≤ 20× the cost of 16).

use std::path::Path;
use std::time::{Duration, Instant};

use glam::DVec3;
use serde::Serialize;

use super::machine::Machine;
use crate::Precision;
use crate::codegen::Variant;
use crate::frame::{Frame, Outcome};
use crate::gpu::{Context, DeviceInfo, DispatchConfig, GpuOptions};
use crate::render::{KernelSource, VulkanRenderer, VulkanSettings};

use crate::scene::builder::{sphere, union};
use crate::scene::{AoSettings, Background, Camera, Light, Material, Scene, Settings};

/// Edge of the square wall the scaled scenes' spheres fill, in world units.
pub const WALL: f64 = 4.0;

/// Sphere radius as a share of the grid spacing in the scaled scenes.
pub const RADIUS_SHARE: f64 = 0.35;

/// A scaled scene: `k × k` spheres (`primitives = k²`) on a grid filling a fixed square wall
/// facing the camera, radius `0.35 ×` the spacing, so every scene covers the same share of the
/// screen (≈ 38 % of the wall) whatever its primitive count. One material, the seed's light,
/// ambient occlusion and background. `None` unless `primitives` is a positive square.
pub fn scaled_scene(primitives: u32) -> Option<Scene> {
    let k = (f64::from(primitives).sqrt().round()) as u32;
    if k == 0 || k * k != primitives {
        return None;
    }
    let spacing = WALL / f64::from(k);
    let r = RADIUS_SHARE * spacing;
    let mut spheres = Vec::with_capacity(primitives as usize);
    for j in 0..k {
        for i in 0..k {
            let x = -0.5 * WALL + spacing * (f64::from(i) + 0.5);
            let y = -0.5 * WALL + spacing * (f64::from(j) + 0.5);
            spheres.push(sphere(r).translate([x, y, 0.0]));
        }
    }
    let root = union(spheres).material(Material::new([0.85, 0.55, 0.3], 16.0, 0.4));
    Some(Scene {
        camera: Camera {
            eye: DVec3::new(0.0, 0.0, -6.0),
            target: DVec3::ZERO,
            up: DVec3::Y,
            fov: 45.0,
        },
        lights: vec![Light::Point {
            position: DVec3::new(-4.0, 7.0, -6.0),
            color: DVec3::ONE,
            intensity: 1.0,
        }],
        background: Background::Gradient {
            top: DVec3::new(0.35, 0.45, 0.7),
            bottom: DVec3::new(0.05, 0.05, 0.08),
        },
        ambient: DVec3::splat(0.25),
        exposure: 1.6,
        settings: Settings {
            far: 20.0,
            ao: Some(AoSettings::default()),
            ..Settings::default()
        },
        root,
    })
}

/// Errors of the bench report.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// The device failed or refused the work.
    #[error(transparent)]
    Gpu(#[from] crate::gpu::GpuError),
    /// A kernel did not compile.
    #[error(transparent)]
    Codegen(#[from] crate::codegen::CodegenError),
    /// A bad option.
    #[error("invalid bench: {0}")]
    Invalid(String),
}

/// Result of the bench report.
pub type Result<T, E = BenchError> = std::result::Result<T, E>;

/// Seconds of timed samples the fastest runner of a case gets at least (short renders are
/// repeated more than [`BenchSpec::repeats`]).
pub const MIN_TIMED_S: f64 = 0.6;

/// Most timed renders per runner and case.
pub const MAX_REPEATS: usize = 60;

/// The hand-written kernel of the seed scene.
pub const BASELINE_SEED: &str = include_str!("../../shaders/baseline_seed.comp");

/// The hand-written kernel of the scaled scenes (`SPHERE_COUNT` defined by [`baseline_spheres`]).
pub const BASELINE_SPHERES: &str = include_str!("../../shaders/baseline_spheres.comp");

/// The hand-written kernel of [`scaled_scene`]`(primitives)`: its source (with `SPHERE_COUNT`)
/// and scene data (the spheres' centres and radius as `vec4`s, std430).
pub fn baseline_spheres(primitives: u32) -> Option<(String, Vec<Vec<u8>>)> {
    let scene = scaled_scene(primitives)?;
    let crate::scene::Node::Material { child, .. } = &scene.root else {
        return None;
    };
    let crate::scene::Node::Union(children) = child.as_ref() else {
        return None;
    };
    let mut data = Vec::with_capacity(children.len() * 16);
    for c in children {
        let crate::scene::Node::Translate { offset, child } = c else {
            return None;
        };
        let crate::scene::Node::Sphere { radius } = child.as_ref() else {
            return None;
        };
        for v in [offset.x, offset.y, offset.z, *radius] {
            data.extend((v as f32).to_le_bytes());
        }
    }
    let source = BASELINE_SPHERES.replacen(
        "#version 450\n",
        &format!("#version 450\n#define SPHERE_COUNT {primitives}\n"),
        1,
    );
    Some((source, vec![data]))
}

/// A GLSL compute kernel that follows [`crate::abi`] rendered in one dispatch (one tile
/// covering the image), with its compile and pipeline times.
#[derive(Debug, Clone)]
pub struct OneDispatch {
    /// The records.
    pub render: crate::gpu::GpuRender,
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

/// The pipeline of a GLSL kernel that follows [`crate::abi`], compiled as the generated kernels
/// are (shaderc, optimised), with its compile and pipeline times.
fn source_kernel(
    ctx: &Context,
    name: &str,
    source: &str,
    data: &[Vec<u8>],
    workgroup: [u32; 2],
) -> Result<(std::sync::Arc<crate::gpu::Kernel>, Duration, Duration)> {
    let start = Instant::now();
    let words = crate::codegen::compile_glsl(name, source)?;
    let compile = start.elapsed();
    let start = Instant::now();
    let kernel = ctx.pipeline_with_data(&words, workgroup, data)?;
    Ok((kernel, compile, start.elapsed()))
}

fn one_dispatch(width: u32, height: u32) -> DispatchConfig {
    DispatchConfig {
        tile: [width, height],
        tiles_per_batch: 1,
        in_flight: 1,
        flags: 0,
    }
}

/// What the bench measures and on what.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    /// Image size of the seed scene (`None`: no seed case).
    pub seed_size: Option<(u32, u32)>,
    /// Image size of the scaled scenes (smaller than the seed's by default: the hand-written
    /// kernel loops over every sphere, about 20 s a render for 4096 at 512×384 on lavapipe).
    pub scaled_size: (u32, u32),
    /// Primitive counts of the scaled scenes (positive squares).
    pub primitives: Vec<u32>,
    /// Timed renders per runner and case (after one untimed render).
    pub repeats: usize,
    /// Workgroup size of every Vulkan kernel.
    pub workgroup: [u32; 2],
    /// Tile size of the generated kernels' renders.
    pub tile: [u32; 2],
    /// Time the CPU reference too.
    pub cpu: bool,
    /// The device and validation.
    pub gpu: GpuOptions,
}

impl Default for BenchSpec {
    fn default() -> Self {
        BenchSpec {
            seed_size: Some((1024, 768)),
            scaled_size: (512, 384),
            primitives: vec![1, 16, 256, 4096],
            repeats: 3,
            workgroup: VulkanSettings::default().workgroup,
            tile: VulkanSettings::default().tile,
            cpu: true,
            gpu: GpuOptions::default(),
        }
    }
}

impl BenchSpec {
    /// Checks the spec before any device work.
    pub fn validate(&self) -> Result<()> {
        let invalid = |m: String| Err(BenchError::Invalid(m));
        if self.repeats == 0 {
            return invalid("repeats must be at least 1".into());
        }
        for (what, (w, h)) in [
            ("size", self.seed_size),
            ("scaled size", Some(self.scaled_size)),
        ]
        .into_iter()
        .filter_map(|(n, s)| s.map(|s| (n, s)))
        {
            if w == 0 || h == 0 {
                return invalid(format!(
                    "{what} {w}×{h}: width and height must be at least 1"
                ));
            }
            crate::render::check_frame_fits(w, h, None)?;
        }
        for &n in &self.primitives {
            if scaled_scene(n).is_none() {
                return invalid(format!(
                    "{n} primitives: the scaled scenes take positive squares (1, 16, 256, 4096, …)"
                ));
            }
        }
        if self.seed_size.is_none() && self.primitives.is_empty() {
            return invalid("nothing to measure: no seed case and no primitive counts".into());
        }
        if self.tile.contains(&0) || self.workgroup.contains(&0) {
            return invalid("tile and workgroup sizes must be at least 1".into());
        }
        Ok(())
    }
}

/// The measured implementations.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Runner {
    /// The Vulkan backend with the scene's specialised kernel.
    Specialised,
    /// The Vulkan backend with the all-features kernel.
    AllFeatures,
    /// The CPU reference in f32 (rayon over rows).
    Cpu,
    /// The hand-written monolithic kernel, one dispatch.
    HandWritten,
}

impl Runner {
    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Runner::Specialised => "vulkan specialised",
            Runner::AllFeatures => "vulkan all-features",
            Runner::Cpu => "cpu f32",
            Runner::HandWritten => "hand-written glsl",
        }
    }
}

/// How a runner's image compares with the specialised kernel's (linear RGB).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Agreement {
    /// Pixels that hit in one image and not in the other.
    pub hit_flips: usize,
    /// Pixels whose colour differs by more than [`Agreement::TOLERANCE`] in some channel.
    pub beyond_tolerance: usize,
    /// Largest channel difference.
    pub max_abs: f32,
    /// Pixels compared.
    pub pixels: usize,
}

impl Agreement {
    /// The colour tolerance of [`Agreement::beyond_tolerance`].
    pub const TOLERANCE: f32 = 0.02;

    /// Compares two frames of one size.
    pub fn of(a: &Frame, b: &Frame) -> Agreement {
        let mut out = Agreement {
            hit_flips: 0,
            beyond_tolerance: 0,
            max_abs: 0.0,
            pixels: a.len().min(b.len()),
        };
        for i in 0..out.pixels {
            if (a.outcome[i] == Outcome::Hit) != (b.outcome[i] == Outcome::Hit) {
                out.hit_flips += 1;
            }
            let d = (0..3)
                .map(|c| (a.color[i][c] - b.color[i][c]).abs())
                .fold(
                    0.0f32,
                    |m, v| if v.is_nan() { f32::INFINITY } else { m.max(v) },
                );
            out.max_abs = out.max_abs.max(d);
            if d > Self::TOLERANCE {
                out.beyond_tolerance += 1;
            }
        }
        out
    }

    /// Share of the pixels beyond the tolerance or flipped, in percent.
    pub fn percent_differing(&self) -> f64 {
        100.0 * self.beyond_tolerance.max(self.hit_flips) as f64 / self.pixels.max(1) as f64
    }
}

/// One runner's measurement of one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurement {
    /// What was measured.
    pub runner: Runner,
    /// Host wall time of each timed render, seconds.
    pub samples_s: Vec<f64>,
    /// Median of the samples, seconds.
    pub median_s: f64,
    /// Rays (pixels) per second at the median.
    pub rays_per_s: f64,
    /// GPU time of the median render's dispatches (timestamps), seconds; `None` on the CPU.
    pub gpu_s: Option<f64>,
    /// Source to pipeline (or `None` on the CPU): GLSL generation and shaderc, seconds.
    pub compile_s: Option<f64>,
    /// Pipeline creation, seconds.
    pub pipeline_s: Option<f64>,
    /// The image against the specialised kernel's (`None` for the specialised kernel itself).
    pub agreement: Option<Agreement>,
    /// Pixels of its image the driver did not let the kernel finish
    /// ([`crate::frame::Outcome::LoopLimit`]): its time is then that of a cut-short render.
    pub not_computed: usize,
}

/// One scene at one size.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Case {
    /// `seed` or `scaled-N`.
    pub name: String,
    /// Timed renders per runner: [`BenchSpec::repeats`], or more for short renders (until the
    /// fastest runner has [`MIN_TIMED_S`] of samples, at most [`MAX_REPEATS`]).
    pub repeats: usize,
    /// Primitives in the scene.
    pub primitives: usize,
    /// Width.
    pub width: u32,
    /// Height.
    pub height: u32,
    /// Share of the pixels that hit the scene (specialised kernel), percent.
    pub coverage_percent: f64,
    /// Share of the rays not marched because they miss the scene's bounds, percent.
    pub skipped_percent: f64,
    /// Mean march steps per pixel (specialised kernel).
    pub mean_steps: f64,
    /// The measurements, specialised first.
    pub runs: Vec<Measurement>,
}

impl Case {
    /// The measurement of a runner.
    pub fn run(&self, r: Runner) -> Option<&Measurement> {
        self.runs.iter().find(|m| m.runner == r)
    }

    /// Rays/s of `a` over rays/s of `b`.
    pub fn ratio(&self, a: Runner, b: Runner) -> Option<f64> {
        Some(self.run(a)?.rays_per_s / self.run(b)?.rays_per_s)
    }
}

/// Compilation of the seed scene's specialised kernel, cold and with warm caches.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompileReport {
    /// Scene to pipeline ready with empty caches: GLSL generation, shaderc, pipeline creation.
    pub cold_s: f64,
    /// Of which GLSL generation and shaderc.
    pub cold_compile_s: f64,
    /// Of which pipeline creation.
    pub cold_pipeline_s: f64,
    /// The first render's wall time, compilation included.
    pub cold_render_s: f64,
    /// Scene to pipeline ready for a new renderer (as a new process) on the same cache folder:
    /// GLSL generation, SPIR-V read from the disk cache, pipeline creation primed by the saved
    /// pipeline cache.
    pub warm_s: f64,
    /// Of which generation and the SPIR-V read.
    pub warm_compile_s: f64,
    /// Of which pipeline creation.
    pub warm_pipeline_s: f64,
    /// Where the warm render's SPIR-V came from (the disk cache, unless it could not be used).
    pub warm_source: KernelSource,
    /// That second render's wall time, everything included.
    pub warm_render_s: f64,
    /// Bytes of the saved pipeline cache.
    pub pipeline_cache_bytes: u64,
    /// The two renders' images are bit-identical.
    pub identical: bool,
}

/// A project target checked on the run's numbers.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Target {
    /// What is compared.
    pub what: String,
    /// The measured value.
    pub value: f64,
    /// The bound.
    pub bound: f64,
    /// `true` when the value must be at least the bound, `false` when at most.
    pub at_least: bool,
    /// Whether the target holds.
    pub met: bool,
}

/// The whole benchmark.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// The host.
    pub machine: Machine,
    /// The Vulkan device.
    pub device: DeviceInfo,
    /// Timed renders per runner and case.
    pub repeats: usize,
    /// Workgroup of every kernel.
    pub workgroup: [u32; 2],
    /// Tile of the generated kernels' renders.
    pub tile: [u32; 2],
    /// The cases.
    pub cases: Vec<Case>,
    /// Compile times and the warm-cache render of the seed scene.
    pub compile: Option<CompileReport>,
    /// The targets.
    pub targets: Vec<Target>,
    /// Total wall time of the bench, seconds.
    pub wall_s: f64,
    /// Warnings and errors of the validation layer from every context the bench created (when
    /// validation was on).
    pub validation_problems: Vec<String>,
}

/// The validation layer's warnings and errors recorded by a context.
fn problems(ctx: &Context) -> Vec<String> {
    ctx.validation_log()
        .problems()
        .iter()
        .map(|m| m.to_string())
        .collect()
}

/// Primitives (leaves) of a tree.
fn leaves(n: &crate::scene::Node) -> usize {
    let kids = n.children();
    if kids.is_empty() {
        1
    } else {
        kids.iter().map(|(_, c)| leaves(c)).sum()
    }
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// A runner set up for a case: renders the case's image once.
enum Prepared<'a> {
    Vulkan {
        renderer: &'a VulkanRenderer,
        settings: VulkanSettings,
        compile: Duration,
        pipeline: Duration,
    },
    Cpu,
    Hand {
        ctx: &'a Context,
        kernel: std::sync::Arc<crate::gpu::Kernel>,
        compile: Duration,
        pipeline: Duration,
    },
}

struct Timed {
    wall: f64,
    gpu: Option<f64>,
    frame: Frame,
}

impl Prepared<'_> {
    fn render(&self, scene: &Scene, w: u32, h: u32) -> Result<Timed> {
        match self {
            Prepared::Vulkan {
                renderer, settings, ..
            } => {
                let r = renderer.render(scene, w, h, settings, &mut |_, _| {})?;
                Ok(Timed {
                    wall: r.wall.as_secs_f64(),
                    gpu: r.timing.and_then(|t| t.gpu_span_ns).map(|n| n * 1e-9),
                    frame: r.frame,
                })
            }
            Prepared::Cpu => {
                let start = Instant::now();
                let frame = crate::cpu::render(scene, w, h, Precision::F32, &|_| {});
                Ok(Timed {
                    wall: start.elapsed().as_secs_f64(),
                    gpu: None,
                    frame,
                })
            }
            Prepared::Hand { ctx, kernel, .. } => {
                let start = Instant::now();
                let r = ctx.render(kernel, w, h, &one_dispatch(w, h), &mut |_, _| {})?;
                let frame = r.to_frame();
                Ok(Timed {
                    wall: start.elapsed().as_secs_f64(),
                    gpu: r.timing.gpu_span_ns.map(|n| n * 1e-9),
                    frame,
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
            Prepared::Cpu => (None, None),
        }
    }
}

/// Measures one case: every runner once untimed, then `repeats` timed renders round-robin.
fn measure_case(
    spec: &BenchSpec,
    renderer: &VulkanRenderer,
    name: &str,
    scene: &Scene,
    (w, h): (u32, u32),
    hand: Option<(String, Vec<Vec<u8>>)>,
    progress: &mut dyn FnMut(&str),
) -> Result<Case> {
    let mut runners: Vec<(Runner, Prepared)> = Vec::new();
    for (runner, variant) in [
        (Runner::Specialised, Variant::Specialised),
        (Runner::AllFeatures, Variant::AllFeatures),
    ] {
        let settings = VulkanSettings {
            precision: Precision::F32,
            variant,
            workgroup: spec.workgroup,
            tile: spec.tile,
            ..VulkanSettings::default()
        };
        let (_, compile, pipeline) = renderer.prepare(scene, &settings)?;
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
    }
    if let Some((source, data)) = hand {
        let ctx = renderer.context();
        let label = format!("{name} hand-written kernel");
        let (kernel, compile, pipeline) =
            source_kernel(ctx, &label, &source, &data, spec.workgroup)?;
        runners.push((
            Runner::HandWritten,
            Prepared::Hand {
                ctx,
                kernel,
                compile,
                pipeline,
            },
        ));
    }
    let mut frames: Vec<Option<Frame>> = vec![None; runners.len()];
    let mut samples: Vec<Vec<(f64, Option<f64>)>> = vec![Vec::new(); runners.len()];
    let mut fastest = f64::INFINITY;
    for (i, (runner, p)) in runners.iter().enumerate() {
        progress(&format!("{name}: warm-up {}", runner.name()));
        let t = p.render(scene, w, h)?;
        fastest = fastest.min(t.wall);
        frames[i] = Some(t.frame);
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
        runs.push(Measurement {
            runner: *runner,
            samples_s: walls,
            median_s: m,
            rays_per_s: f64::from(w) * f64::from(h) / m,
            gpu_s: at_median,
            compile_s: compile,
            pipeline_s: pipeline,
            agreement: frames[i].as_ref().map(|f| Agreement::of(f, &reference)),
            not_computed: frames[i].as_ref().unwrap_or(&reference).loop_limited(),
        });
    }
    let pixels = reference.len().max(1) as f64;
    let [hit, ..] = reference.outcome_counts();
    let skipped = reference.steps.iter().filter(|&&s| s == 0).count();
    let steps: f64 = reference.steps.iter().map(|&s| f64::from(s)).sum();
    Ok(Case {
        name: name.to_string(),
        repeats,
        primitives: leaves(&scene.root),
        width: w,
        height: h,
        coverage_percent: 100.0 * hit as f64 / pixels,
        skipped_percent: 100.0 * skipped as f64 / pixels,
        mean_steps: steps / pixels,
        runs,
    })
}

/// Compiles and renders the seed scene with an empty cache folder, then again with a new
/// renderer on the same folder (what a second process sees).
fn measure_compile(
    spec: &BenchSpec,
    dir: &Path,
    (w, h): (u32, u32),
    found: &mut Vec<String>,
) -> Result<CompileReport> {
    let scene = Scene::seed();
    let settings = VulkanSettings {
        workgroup: spec.workgroup,
        tile: spec.tile,
        ..VulkanSettings::default()
    };
    let cold = {
        let r = VulkanRenderer::with_cache_dir(&spec.gpu, dir)?;
        let out = r.render(&scene, w, h, &settings, &mut |_, _| {})?;
        found.extend(problems(r.context()));
        out
    };
    let r = VulkanRenderer::with_cache_dir(&spec.gpu, dir)?;
    let warm = r.render(&scene, w, h, &settings, &mut |_, _| {})?;
    found.extend(problems(r.context()));
    let cache = dir.join(crate::render::PIPELINE_CACHE_FILE);
    Ok(CompileReport {
        cold_s: (cold.compile + cold.pipeline).as_secs_f64(),
        cold_compile_s: cold.compile.as_secs_f64(),
        cold_pipeline_s: cold.pipeline.as_secs_f64(),
        cold_render_s: cold.wall.as_secs_f64(),
        warm_s: (warm.compile + warm.pipeline).as_secs_f64(),
        warm_compile_s: warm.compile.as_secs_f64(),
        warm_pipeline_s: warm.pipeline.as_secs_f64(),
        warm_source: warm.kernel_source.unwrap_or(KernelSource::Compiled),
        warm_render_s: warm.wall.as_secs_f64(),
        pipeline_cache_bytes: std::fs::metadata(&cache).map_or(0, |m| m.len()),
        identical: cold.frame == warm.frame,
    })
}

/// Runs the benchmark. `cache_dir` is an empty folder the compile measurement may fill (the
/// caller removes it); `progress` hears what is being measured.
pub fn run(
    spec: &BenchSpec,
    cache_dir: &Path,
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
            Some((BASELINE_SEED.to_string(), Vec::new())),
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
            baseline_spheres(n),
            progress,
        )?);
    }
    let mut validation_problems = problems(renderer.context());
    drop(renderer);
    progress("compile: cold and warm caches");
    let compile = match spec.seed_size {
        Some(size) => Some(measure_compile(
            spec,
            cache_dir,
            size,
            &mut validation_problems,
        )?),
        None => None,
    };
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
        targets: Vec::new(),
        wall_s: 0.0,
        validation_problems,
    };
    report.targets = report.check_targets();
    report.wall_s = start.elapsed().as_secs_f64();
    Ok(report)
}

/// The project's lavapipe targets that `cases` can check: specialised ≥ 1.0× hand-written (each
/// case), Vulkan ≥ 2× the CPU reference (seed), specialised ≥ 1.2× all-features (`scaled-1`, the
/// sphere-only scene), and `scaled-4096` at most 20× the time of `scaled-16` (medians).
pub fn targets(cases: &[Case]) -> Vec<Target> {
    let case = |name: &str| cases.iter().find(|c| c.name == name);
    let mut out = Vec::new();
    let mut push = |what: String, value: Option<f64>, bound: f64, at_least: bool| {
        if let Some(value) = value {
            let met = if at_least {
                value >= bound
            } else {
                value <= bound
            };
            out.push(Target {
                what,
                value,
                bound,
                at_least,
                met,
            });
        }
    };
    for c in cases {
        push(
            format!("{}: specialised / hand-written", c.name),
            c.ratio(Runner::Specialised, Runner::HandWritten),
            1.0,
            true,
        );
    }
    if let Some(c) = case("seed") {
        push(
            "seed: vulkan specialised / cpu f32".into(),
            c.ratio(Runner::Specialised, Runner::Cpu),
            2.0,
            true,
        );
    }
    if let Some(c) = case("scaled-1") {
        push(
            "scaled-1 (sphere only): specialised / all-features".into(),
            c.ratio(Runner::Specialised, Runner::AllFeatures),
            1.2,
            true,
        );
    }
    if let (Some(a), Some(b)) = (case("scaled-4096"), case("scaled-16")) {
        let t = |c: &Case| c.run(Runner::Specialised).map(|m| m.median_s);
        push(
            "specialised time: scaled-4096 / scaled-16".into(),
            t(a).zip(t(b)).map(|(a, b)| a / b),
            20.0,
            false,
        );
    }
    out
}

impl BenchReport {
    /// A case by name.
    pub fn case(&self, name: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.name == name)
    }

    /// The project's targets that this run's cases can check ([`targets`]).
    pub fn check_targets(&self) -> Vec<Target> {
        targets(&self.cases)
    }

    /// True when every target holds.
    pub fn targets_met(&self) -> bool {
        self.targets.iter().all(|t| t.met)
    }

    /// The report as text: machine and device, one table per case, the ratios, compile times,
    /// the targets.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let m = &self.machine;
        let d = &self.device;
        let _ = writeln!(o, "machine: {}", m.describe());
        let _ = writeln!(
            o,
            "device:  {} ({}), driver {} {} (version {}), Vulkan {}",
            d.name, d.device_type, d.driver_name, d.driver_info, d.driver_version, d.api_version
        );
        let _ = writeln!(
            o,
            "method:  1 untimed + at least {} timed renders per runner (more for short renders), \
             round-robin; median host wall time with the kernel ready; workgroup {}×{}, tiles {}×{} \
             (hand-written: one dispatch)",
            self.repeats, self.workgroup[0], self.workgroup[1], self.tile[0], self.tile[1]
        );
        if let Some(w) = m.load_warning() {
            let _ = writeln!(o, "warning: {w}");
        }
        let note = crate::render::workgroup_note(&d.device_type, d.subgroup_size, self.workgroup);
        if let Some(note) = note {
            let _ = writeln!(o, "note:    {note}");
        }
        if self
            .cases
            .iter()
            .flat_map(|c| &c.runs)
            .any(|r| r.not_computed > 0)
        {
            let _ = writeln!(
                o,
                "warning: some runners did not compute every pixel (NOT COMPUTED below): {} \
                 ended their kernels' loops early (its loop limit), so their times are of \
                 cut-short renders, not of the scene",
                d.name
            );
        }
        for c in &self.cases {
            let _ = writeln!(
                o,
                "\n{} ({} primitives, {}×{}): {:.1} % of pixels hit, {:.1} % of rays skipped by the \
                 scene bounds, {:.1} steps per pixel, {} timed renders per runner",
                c.name,
                c.primitives,
                c.width,
                c.height,
                c.coverage_percent,
                c.skipped_percent,
                c.mean_steps,
                c.repeats
            );
            let _ = writeln!(
                o,
                "  {:<20} {:>10} {:>10} {:>10} {:>12} {:>9} {:>10}  image vs specialised",
                "runner", "median s", "GPU s", "Mrays/s", "vs special.", "compile s", "pipeline ms"
            );
            let base = c.run(Runner::Specialised).map(|m| m.rays_per_s);
            for r in &c.runs {
                let vs = base.map_or(String::new(), |b| format!("{:.2}×", r.rays_per_s / b));
                let cut = if r.not_computed > 0 {
                    format!(
                        "NOT COMPUTED: {} pixels (driver loop limit); ",
                        r.not_computed
                    )
                } else {
                    String::new()
                };
                let image = match &r.agreement {
                    None => "(reference)".to_string(),
                    Some(a) if a.hit_flips == 0 && a.beyond_tolerance == 0 => {
                        format!("same (max |Δ| {:.1e})", a.max_abs)
                    }
                    Some(a) => format!(
                        "{:.3} % differ ({} flips, {} beyond {}), max |Δ| {:.2}",
                        a.percent_differing(),
                        a.hit_flips,
                        a.beyond_tolerance,
                        Agreement::TOLERANCE,
                        a.max_abs
                    ),
                };
                let _ = writeln!(
                    o,
                    "  {:<20} {:>10.4} {:>10} {:>10.3} {:>12} {:>9} {:>10}  {cut}{image}",
                    r.runner.name(),
                    r.median_s,
                    r.gpu_s.map_or("-".into(), |g| format!("{g:.4}")),
                    r.rays_per_s / 1e6,
                    vs,
                    r.compile_s.map_or("-".into(), |v| format!("{v:.3}")),
                    r.pipeline_s
                        .map_or("-".into(), |v| format!("{:.1}", v * 1e3)),
                );
            }
            let ratio = |a, b| c.ratio(a, b).map_or("-".into(), |r| format!("{r:.2}×"));
            let _ = writeln!(
                o,
                "  ratios: specialised/hand-written {}, specialised/all-features {}, specialised/cpu {}, all-features/cpu {}",
                ratio(Runner::Specialised, Runner::HandWritten),
                ratio(Runner::Specialised, Runner::AllFeatures),
                ratio(Runner::Specialised, Runner::Cpu),
                ratio(Runner::AllFeatures, Runner::Cpu),
            );
        }
        let scaled: Vec<&Case> = self
            .cases
            .iter()
            .filter(|c| c.name.starts_with("scaled-"))
            .collect();
        if scaled.len() > 1 {
            let _ = writeln!(
                o,
                "\ncost against primitive count (time relative to the smallest scene):"
            );
            for r in [
                Runner::Specialised,
                Runner::AllFeatures,
                Runner::Cpu,
                Runner::HandWritten,
            ] {
                let times: Vec<Option<f64>> = scaled
                    .iter()
                    .map(|c| c.run(r).map(|m| m.median_s))
                    .collect();
                let Some(Some(first)) = times.first().copied() else {
                    continue;
                };
                let cells: Vec<String> = scaled
                    .iter()
                    .zip(&times)
                    .map(|(c, t)| match t {
                        Some(t) => format!("{}: {:.2}×", c.primitives, t / first),
                        None => format!("{}: -", c.primitives),
                    })
                    .collect();
                let _ = writeln!(o, "  {:<20} {}", r.name(), cells.join("  "));
            }
        }
        if let Some(k) = &self.compile {
            let _ = writeln!(o);
            let _ = writeln!(
                o,
                "compile (seed, scene to pipeline ready, empty caches): {:.3} s (generate + shaderc {:.3} s, pipeline {:.1} ms); first render {:.3} s",
                k.cold_s,
                k.cold_compile_s,
                k.cold_pipeline_s * 1e3,
                k.cold_render_s
            );
            let _ = writeln!(
                o,
                "second render, new renderer on the same cache folder: scene to pipeline ready {:.3} s (generate + SPIR-V from {:?} {:.3} s, pipeline {:.1} ms from a {} byte pipeline cache); render {:.3} s{}",
                k.warm_s,
                k.warm_source,
                k.warm_compile_s,
                k.warm_pipeline_s * 1e3,
                k.pipeline_cache_bytes,
                k.warm_render_s,
                if k.identical {
                    ", image identical"
                } else {
                    ", IMAGE DIFFERS"
                }
            );
        }
        if !self.targets.is_empty() {
            let _ = writeln!(o, "\ntargets:");
            for t in &self.targets {
                let _ = writeln!(
                    o,
                    "  {:<8} {}: {:.2} ({} {:.2})",
                    if t.met { "met" } else { "MISSED" },
                    t.what,
                    t.value,
                    if t.at_least { "≥" } else { "≤" },
                    t.bound
                );
            }
        }
        let _ = writeln!(o, "\nbench wall time {:.1} s", self.wall_s);
        o
    }

    /// The report as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a bench report serialises")
    }
}
