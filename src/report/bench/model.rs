//! The bench's data: what it measures (the spec, the scaled scenes, the hand-written kernels)
//! and what it found (cases, measurements, agreement, targets).

use glam::DVec3;
use serde::Serialize;

use crate::frame::{Frame, Outcome};
use crate::render::{DeviceInfo, GpuOptions, KernelSource, VulkanSettings};
use crate::report::common::machine::Machine;

use super::{CpuPort, ORACLE_WIDTH, OracleJudgement, SphereBvh, Verdict};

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

/// A flat grid of `primitives` spheres seen from above at an angle (the scene of docs/scale.md's
/// large-scene figures, `sphere_grid` of the tests): spheres that are no wall, so the plan
/// culls them with its BVH and cell lists, whose scene data a warm process reads, checks and
/// uploads. `None` for zero.
pub fn floor_grid_scene(primitives: u32) -> Option<Scene> {
    if primitives == 0 {
        return None;
    }
    let side = f64::from(primitives).sqrt().ceil();
    let step = 20.0 / side;
    let spheres = (0..primitives).map(|i| {
        let (x, z) = (f64::from(i) % side, (f64::from(i) / side).floor());
        sphere(0.4 * step).translate([-10.0 + x * step, 0.0, -10.0 + z * step])
    });
    let mut scene = scaled_scene(1).expect("one sphere");
    scene.root = union(spheres.collect::<Vec<_>>());
    scene.camera = Camera {
        eye: DVec3::new(0.0, 8.0, -14.0),
        target: DVec3::ZERO,
        up: DVec3::Y,
        fov: 50.0,
    };
    scene.settings = Settings::default();
    Some(scene)
}

/// Errors of the bench report.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Rendering failed.
    #[error(transparent)]
    Render(#[from] crate::render::RenderError),
    /// The device failed or refused the work.
    #[error(transparent)]
    Gpu(#[from] crate::render::GpuError),
    /// A kernel did not compile.
    #[error(transparent)]
    Codegen(#[from] crate::render::CodegenError),
    /// The oracle refused the scene.
    #[error(transparent)]
    Oracle(#[from] crate::oracle::OracleError),
    /// A bad option.
    #[error("invalid bench: {0}")]
    Invalid(String),
    /// A render process of the compile measurement could not be run or failed.
    #[error("compile measurement: {0}")]
    Process(String),
}

/// Result of the bench report.
pub type Result<T, E = BenchError> = std::result::Result<T, E>;

/// Seconds of timed samples the fastest runner of a case gets at least (short renders are
/// repeated more than [`BenchSpec::repeats`]).
pub const MIN_TIMED_S: f64 = 0.6;

/// Most timed renders per runner and case.
pub const MAX_REPEATS: usize = 60;

/// The seed scene's hand-written kernel the bench measures against: analytic floor and spheres,
/// the column marched within its box and cylinder by its own Lipschitz bound.
pub const OPTIMISED_SEED: &str = include_str!("../../../shaders/bench/optimised_seed.comp");

/// The hand-written kernel of the scaled scenes (`SPHERE_COUNT` defined by [`baseline_spheres`]).
pub const BASELINE_SPHERES: &str = include_str!("../../../shaders/bench/baseline_spheres.comp");

/// The spheres of [`scaled_scene`]`(primitives)`, read back from its tree: each one's centre and
/// radius, and the wall's half depth (the largest `|z| + radius`). `None` unless `primitives` is
/// a positive square. What the hand-written kernels ([`baseline_spheres`], [`CpuPort`]) draw.
pub fn scaled_spheres(primitives: u32) -> Option<(Vec<[f64; 4]>, f64)> {
    let scene = scaled_scene(primitives)?;
    let crate::scene::Node::Material { child, .. } = &scene.root else {
        return None;
    };
    let crate::scene::Node::Union(children) = child.as_ref() else {
        return None;
    };
    let mut spheres = Vec::with_capacity(children.len());
    let mut depth = 0.0f64;
    for c in children {
        let crate::scene::Node::Translate { offset, child } = c else {
            return None;
        };
        let crate::scene::Node::Sphere { radius } = child.as_ref() else {
            return None;
        };
        depth = depth.max(offset.z.abs() + radius);
        spheres.push([offset.x, offset.y, offset.z, *radius]);
    }
    Some((spheres, depth))
}

/// Sphere count from which the hand-written sphere kernels walk a BVH ([`SphereBvh`]) instead
/// of looping over every sphere: where the tree starts to pay. Measured on lavapipe (512×384
/// in one dispatch, GPU time, median of 8 renders, the loop against the BVH): 16 spheres 0.018
/// against 0.047 s, 64 spheres 0.163 (0.092–0.245) against 0.074 s, 256 spheres 0.348
/// against 0.105 s; at 4096 the BVH takes 0.17 s and the loop is cut short by llvmpipe's loop
/// limit (a wrong picture, 6.8 s a render in the bench's tiles).
pub const SPHERE_BVH_FROM: u32 = 64;

/// The hand-written kernel of [`scaled_scene`]`(primitives)`: its source (with `SPHERE_COUNT`,
/// and `SPHERE_BVH` from [`SPHERE_BVH_FROM`] spheres up) and scene data (the spheres' centres
/// and radius as `vec4`s, std430; with the BVH, in its leaves' order, and its nodes).
pub fn baseline_spheres(primitives: u32) -> Option<(String, Vec<Vec<u8>>)> {
    baseline_spheres_with(primitives, primitives >= SPHERE_BVH_FROM)
}

/// The spheres of [`scaled_scene`]`(primitives)` as the hand-written kernels hold them (f32),
/// the wall's half depth, and their BVH when `bvh` ([`baseline_spheres`] and [`CpuPort`]: one
/// conversion, one tree).
pub fn hand_written_spheres(
    primitives: u32,
    bvh: bool,
) -> Option<(Vec<[f32; 4]>, f64, Option<SphereBvh>)> {
    let (spheres, depth) = scaled_spheres(primitives)?;
    let spheres: Vec<[f32; 4]> = spheres.iter().map(|s| s.map(|v| v as f32)).collect();
    let tree = if bvh {
        Some(SphereBvh::build(&spheres)?)
    } else {
        None
    };
    Some((spheres, depth, tree))
}

/// [`baseline_spheres`] with the BVH or the loop, whatever the count (to compare the two).
pub fn baseline_spheres_with(primitives: u32, bvh: bool) -> Option<(String, Vec<Vec<u8>>)> {
    let (spheres, depth, tree) = hand_written_spheres(primitives, bvh)?;
    let (data, define) = if let Some(tree) = tree {
        (
            vec![tree.sphere_bytes(), tree.node_bytes()],
            "#define SPHERE_BVH\n",
        )
    } else {
        let bytes = spheres.iter().flatten().flat_map(|v| v.to_le_bytes());
        (vec![bytes.collect()], "")
    };
    let source = crate::render::after_version_line(
        BASELINE_SPHERES,
        &format!("#define SPHERE_COUNT {primitives}\n#define WALL_HALF_DEPTH {depth:?}\n{define}"),
    );
    Some((source, data))
}

/// Runs of the compile measurement per scene by default ([`BenchSpec::compile_runs`]).
pub const COMPILE_RUNS: usize = 3;

/// What the bench measures and on what.
#[derive(Debug, Clone, PartialEq)]
pub struct BenchSpec {
    /// Image size of the seed scene (`None`: no seed case).
    pub seed_size: Option<(u32, u32)>,
    /// Image size of the scaled scenes (smaller than the seed's by default: the oracle's
    /// pictures and the CPU runners of thousands of spheres are slow).
    pub scaled_size: (u32, u32),
    /// Primitive counts of the scaled scenes (positive squares).
    pub primitives: Vec<u32>,
    /// Timed renders per runner and case (after one untimed render).
    pub repeats: usize,
    /// Runs of the compile measurement per scene ([`CompileReport`]): each a new `render`
    /// process on an empty cache folder with a kernel new to every cache, then another on the
    /// folder it filled.
    pub compile_runs: usize,
    /// Workgroup size of every Vulkan kernel.
    pub workgroup: [u32; 2],
    /// Tile size of the generated kernels' renders.
    pub tile: [u32; 2],
    /// Time the CPU reference too.
    pub cpu: bool,
    /// Width at which the oracle judges every runner's picture of the cases of up to
    /// [`super::ORACLE_FULL_PRIMITIVES`] primitives (less for larger scenes: [`super::oracle_size`]).
    pub oracle_width: u32,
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
            compile_runs: COMPILE_RUNS,
            workgroup: VulkanSettings::default().workgroup,
            tile: VulkanSettings::default().tile,
            cpu: true,
            oracle_width: ORACLE_WIDTH,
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
        if self.compile_runs == 0 {
            return invalid("compile runs must be at least 1".into());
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
        if self.oracle_width == 0 {
            return invalid("oracle width must be at least 1".into());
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
    /// The Vulkan backend with the specialised kernel marched naively (`--kernel naive`).
    Naive,
    /// The CPU reference in f32 (rayon over rows).
    Cpu,
    /// The hand-written kernel, dispatched in the generated kernels' tiles.
    HandWritten,
    /// The hand-written scalar CPU port of the scene ([`CpuPort`]): the hand-written kernel's
    /// algorithm in plain f32 Rust, rayon over rows.
    CpuPort,
}

impl Runner {
    /// Its name in the table.
    pub fn name(self) -> &'static str {
        match self {
            Runner::Specialised => "vulkan specialised",
            Runner::AllFeatures => "vulkan all-features",
            Runner::Naive => "vulkan naive",
            Runner::Cpu => "cpu f32",
            Runner::HandWritten => "hand-written glsl",
            Runner::CpuPort => "hand-written rust",
        }
    }

    /// How it is dispatched: the Vulkan runners (the hand-written kernels included) in tiles of
    /// workgroups, batched as the renderer batches them; the CPU reference and the CPU port
    /// over rows, one rayon task a row, on rayon's threads.
    pub fn dispatch(self, tile: [u32; 2], workgroup: [u32; 2]) -> String {
        match self {
            Runner::Cpu | Runner::CpuPort => CpuPort::dispatch(),
            _ => {
                let s = VulkanSettings::default();
                format!(
                    "tiles {}×{} of workgroups {}×{}, {} tiles a batch, {} batches in flight",
                    tile[0], tile[1], workgroup[0], workgroup[1], s.tiles_per_batch, s.in_flight
                )
            }
        }
    }
}

/// How a runner's image compares with the specialised kernel's (linear RGB): shown beside the
/// oracle's verdict, which alone decides whether a picture is right ([`OracleJudgement`]).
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
    /// How it is dispatched ([`Runner::dispatch`]).
    pub dispatch: String,
    /// The image against the specialised kernel's (`None` for the specialised kernel itself).
    pub agreement: Option<Agreement>,
    /// Its picture judged by the oracle at a reduced size (`None`: not judged).
    pub oracle: Option<OracleJudgement>,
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
    /// The CPU reference's median time over the CPU port's ([`Runner::CpuPort`]): how much
    /// slower the tree interpreter is than a plain scalar port of the same algorithm (`None`
    /// without both). Informational: no target bounds it.
    pub cpu_reference_over_port: Option<f64>,
}

impl Case {
    /// The measurement of a runner.
    pub fn run(&self, r: Runner) -> Option<&Measurement> {
        self.runs.iter().find(|m| m.runner == r)
    }

    /// The runners whose picture the oracle calls wrong ([`Verdict::Wrong`]): each fails the
    /// case.
    pub fn wrong(&self) -> Vec<Runner> {
        self.runs
            .iter()
            .filter(|m| {
                m.oracle
                    .as_ref()
                    .is_some_and(|o| o.verdict == Verdict::Wrong)
            })
            .map(|m| m.runner)
            .collect()
    }

    /// Rays/s of `a` over rays/s of `b`.
    pub fn ratio(&self, a: Runner, b: Runner) -> Option<f64> {
        Some(self.run(a)?.rays_per_s / self.run(b)?.rays_per_s)
    }
}

/// Compilation of a scene's specialised kernel, cold and with warm caches, each as a new
/// `sdfmarch render` process of a PNG sees it (`render --json`'s `compile_s` and `ready`),
/// [`BenchSpec::compile_runs`] times: each run a cold process (its kernel new to every cache)
/// and a warm one on the folder it filled. `cold_s` and `warm_s` are the medians of the runs
/// (of an even count, the lower of the middle two), every run's in `cold_runs_s` and
/// `warm_runs_s`; the parts of each (`cold_…`, `warm_…`) are the median run's.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CompileReport {
    /// Scene to kernel ready with empty caches — ours and the driver's: the scene's kernel with
    /// a loop bound no cache has seen ([`super::seed_new_to_every_cache`]) — in a new process on
    /// an empty cache folder: the kernel (the compiler's start-up, GLSL generation, shaderc),
    /// pipeline creation and the driver's deferred compile (the warm-up dispatch).
    pub cold_s: f64,
    /// Of which the compiler's start-up (glslang's built-in symbol tables,
    /// [`crate::render::compiler_startup`]), which a new process pays at its first compile.
    pub cold_compiler_startup_s: f64,
    /// Of which GLSL generation and shaderc.
    pub cold_compile_s: f64,
    /// Of which pipeline creation.
    pub cold_pipeline_s: f64,
    /// Of which the warm-up dispatch of one workgroup (the driver's deferred compile).
    pub cold_warmup_s: f64,
    /// The first render's wall time from opening the device, compilation included.
    pub cold_render_s: f64,
    /// What of [`CompileReport::cold_s`] the render waited for once the device was open (the
    /// kernel is compiled on another thread while it opens): `render --json`'s
    /// `ready.after_device_s`.
    pub cold_after_device_s: f64,
    /// Where the first render's SPIR-V came from (compiled, unless a cache was not empty; of
    /// the runs, the first that was not compiled when one was not).
    pub cold_source: KernelSource,
    /// Scene to pipeline ready in a second new process on the same cache folder: the scene's
    /// key and the SPIR-V and scene data read from the kernel cache (checked and validated),
    /// pipeline creation primed by the saved pipeline cache, the warm-up dispatch (the driver's
    /// compile from its own cache).
    pub warm_s: f64,
    /// Of which the key and the kernel's read.
    pub warm_compile_s: f64,
    /// Of which pipeline creation.
    pub warm_pipeline_s: f64,
    /// Of which the warm-up dispatch.
    pub warm_warmup_s: f64,
    /// Where the warm render's SPIR-V came from (the disk cache, unless it could not be used;
    /// of the runs, the first that did not read it when one did not).
    pub warm_source: KernelSource,
    /// That second render's wall time from opening the device, everything included.
    pub warm_render_s: f64,
    /// What of [`CompileReport::warm_s`] it waited for once the device was open.
    pub warm_after_device_s: f64,
    /// Every run's [`CompileReport::cold_s`], in run order.
    pub cold_runs_s: Vec<f64>,
    /// Every run's [`CompileReport::warm_s`], in run order.
    pub warm_runs_s: Vec<f64>,
    /// Bytes of the saved pipeline cache (of the median cold run's folder).
    pub pipeline_cache_bytes: u64,
    /// In every run the two processes wrote the same pixels.
    pub identical: bool,
    /// The step limit of the scene the median cold run drew ([`super::seed_new_to_every_cache`]).
    pub max_steps: u32,
    /// The scene: `seed`, or the largest scaled scene (`scaled-4096`).
    pub scene: String,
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
    /// Runners compared whose pictures the oracle calls wrong (`CASE: RUNNER`): a target with
    /// any is not met, whatever its value.
    pub wrong_pictures: Vec<String>,
    /// Whether the target holds: the bound holds and no picture compared is wrong.
    pub met: bool,
}

/// The whole benchmark.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BenchReport {
    /// The host.
    pub machine: Machine,
    /// The Vulkan device.
    #[serde(serialize_with = "crate::report::common::schema::device_info")]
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
    /// The same on the largest scaled scene and on a [floor grid](floor_grid_scene) of as many
    /// spheres (the warm target holds at every size of scene; their cold compiles have no
    /// target); empty without scaled scenes.
    pub compile_scaled: Vec<CompileReport>,
    /// The targets.
    pub targets: Vec<Target>,
    /// Total wall time of the bench, seconds.
    pub wall_s: f64,
    /// Warnings and errors of the validation layer from every context the bench created (when
    /// validation was on).
    pub validation_problems: Vec<String>,
}
