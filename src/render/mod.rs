//! One entry point over the backends: compile a scene's kernel and render it on a Vulkan device,
//! or render it with the CPU reference, producing a [`Frame`] and the times it took.
//!
//! ```
//! use sdfmarch::gpu::GpuOptions;
//! use sdfmarch::render::{KernelSource, VulkanRenderer, VulkanSettings};
//! use sdfmarch::scene::Scene;
//!
//! let renderer = VulkanRenderer::new(&GpuOptions::default()).expect("a Vulkan device");
//! let scene = Scene::seed();
//! let r = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! assert_eq!(r.frame.len(), 97 * 61);
//! // A second render of the same scene reuses the SPIR-V and the pipeline.
//! let again = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! assert!(again.compile.is_zero() && again.pipeline.is_zero());
//! assert_eq!(again.kernel_source, Some(KernelSource::Memory));
//! assert_eq!(again.frame, r.frame);
//! ```
//!
//! [`VulkanRenderer::with_cache_dir`] also keeps the SPIR-V and the Vulkan pipeline cache on disk,
//! so a render in a later process skips shaderc ([`KernelSource::Disk`]) and primes pipeline
//! creation from the saved cache.

pub mod tuning;

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::codegen;
use crate::frame::Frame;
use crate::gpu::{self, Kernel as GpuKernel};
use crate::scene::Scene;
use crate::{Precision, cpu};

/// Errors of the render layer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The kernel could not be generated or compiled.
    #[error(transparent)]
    Codegen(#[from] codegen::CodegenError),
    /// The Vulkan device failed or refused the work.
    #[error(transparent)]
    Gpu(#[from] gpu::GpuError),
    /// The frame would not fit in host memory.
    #[error(
        "a {width}x{height} frame needs {needed_mib} MiB of host memory but {available_mib} MiB \
         is available; the largest frame of this shape that fits is {fit_w}x{fit_h}"
    )]
    FrameTooLarge {
        /// Requested width.
        width: u32,
        /// Requested height.
        height: u32,
        /// Bytes needed, in MiB.
        needed_mib: u64,
        /// Bytes available, in MiB.
        available_mib: u64,
        /// A width that fits (same aspect).
        fit_w: u32,
        /// A height that fits.
        fit_h: u32,
    },
    /// The cache folder could not be created.
    #[error("cannot use the kernel cache folder {}: {source}", path.display())]
    CacheDir {
        /// The folder.
        path: PathBuf,
        /// What failed.
        source: std::io::Error,
    },
    /// The device lacks what the render needs.
    #[error("device '{device}' cannot render this: {what}")]
    Unsupported {
        /// The device name.
        device: String,
        /// What is missing.
        what: String,
    },
}

/// Result of the render layer.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;

pub use crate::codegen::Variant;
// The device layer as the reports and the command line see it: they reach the GPU through
// this module only (tests/architecture.rs).
pub use crate::gpu::{
    Context, DeviceInfo, DeviceSelector, DispatchConfig, GpuError, GpuOptions, GpuRender, Kernel,
    Severity, TeardownReport, Timing, ValidationLog, ValidationMessage, list_devices, teardown,
    validate_workgroup, validation_from_env,
};

/// Where a render runs: the one backend type of the crate (command line `--backend`, reports).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Backend {
    /// A Vulkan device (compute shader generated for the scene).
    Vulkan,
    /// The CPU reference (rayon).
    Cpu,
}

impl Backend {
    /// The name of the backend on the command line and in reports: `vulkan` or `cpu`.
    pub fn name(self) -> &'static str {
        match self {
            Backend::Vulkan => "vulkan",
            Backend::Cpu => "cpu",
        }
    }
}

/// How to dispatch a Vulkan render.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct VulkanSettings {
    /// Precision of the kernel.
    pub precision: Precision,
    /// Specialised or all-features kernel.
    pub variant: Variant,
    /// Workgroup size (x, y).
    pub workgroup: [u32; 2],
    /// Tile size (clamped to the image).
    pub tile: [u32; 2],
    /// Tiles per command buffer.
    pub tiles_per_batch: u32,
    /// Command buffers in flight.
    pub in_flight: u32,
}

impl Default for VulkanSettings {
    /// f32, specialised, workgroup 8×8 and the dispatch defaults of [`DispatchConfig`].
    fn default() -> Self {
        let dispatch = DispatchConfig::default();
        VulkanSettings {
            precision: Precision::F32,
            variant: Variant::Specialised,
            workgroup: [8, 8],
            tile: dispatch.tile,
            tiles_per_batch: dispatch.tiles_per_batch,
            in_flight: dispatch.in_flight,
        }
    }
}

impl VulkanSettings {
    /// How the tiles of a render with these settings are dispatched, the kernel run with
    /// `flags` (`pc.flags`).
    pub fn dispatch(&self, flags: u32) -> DispatchConfig {
        DispatchConfig {
            tile: self.tile,
            tiles_per_batch: self.tiles_per_batch,
            in_flight: self.in_flight,
            flags,
        }
    }
}

/// A finished render with its times.
#[derive(Debug, Clone)]
pub struct Rendered {
    /// The frame.
    pub frame: Frame,
    /// Scene → SPIR-V (codegen + shaderc); zero when the SPIR-V was cached.
    pub compile: Duration,
    /// SPIR-V → pipeline; zero when the pipeline was cached.
    pub pipeline: Duration,
    /// GPU times (timestamps) and host times of the dispatch; `None` on the CPU backend.
    pub timing: Option<Timing>,
    /// Wall time of the whole render, compilation included.
    pub wall: Duration,
    /// Where the kernel's SPIR-V came from; `None` on the CPU backend.
    pub kernel_source: Option<KernelSource>,
}

/// Where a kernel's SPIR-V came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum KernelSource {
    /// Generated and compiled with shaderc now.
    Compiled,
    /// The renderer's in-memory cache (an earlier render of the same scene in this process).
    Memory,
    /// The SPIR-V disk cache ([`VulkanRenderer::with_cache_dir`]): generated, then loaded
    /// instead of compiled.
    Disk,
}

/// A scene's kernel ready for the device: SPIR-V and the scene data it reads.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct CompiledKernel {
    /// The SPIR-V words.
    pub spirv: Vec<u32>,
    /// The scene data chunks ([`codegen::Kernel::data`]; empty when none).
    pub data: Vec<Vec<u8>>,
    /// The `pc.flags` it renders the scene with ([`codegen::runtime_flags`]).
    pub flags: u32,
}

/// File name of the saved Vulkan pipeline cache in a cache folder.
pub const PIPELINE_CACHE_FILE: &str = "pipeline-cache.bin";

/// Sub-folder of a cache folder holding SPIR-V, one `<hash>.spv` per kernel source.
pub const SPIRV_CACHE_DIR: &str = "spirv";

/// The disk cache key of a kernel: FNV-1a 64 of the crate version and the GLSL the compiler
/// sees (library expanded), so any change of the scene, codegen or library misses.
pub fn spirv_cache_key(kernel: &codegen::Kernel) -> u64 {
    crate::fnv::Fnv1a::new()
        .write(env!("CARGO_PKG_VERSION").as_bytes())
        .write(&[0])
        .write(kernel.expanded_source().as_bytes())
        .finish()
}

type SpirvKey = (u64, Precision, Variant);

/// A kernel's pipeline: the kernel and the workgroup size.
type PipelineKey = (SpirvKey, [u32; 2]);

/// Host bytes a render needs per pixel at its peak: the frame (16 B colour + 4 depth + 4 steps +
/// 4 material + 1 outcome) and the read-back records it is built from (32 B), rounded up.
pub const HOST_BYTES_PER_PIXEL: u64 = 64;

/// Available host memory in bytes (Linux `MemAvailable`), or `None` where unknown.
pub fn available_host_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

/// Refuses, before any work, a frame that would not fit in `available` bytes of host memory
/// (default: [`available_host_memory`]), naming the largest frame of the same shape that fits.
pub fn check_frame_fits(width: u32, height: u32, available: Option<u64>) -> Result<()> {
    let Some(available) = available.or_else(available_host_memory) else {
        return Ok(());
    };
    let pixels = u64::from(width) * u64::from(height);
    let needed = pixels.saturating_mul(HOST_BYTES_PER_PIXEL);
    if needed <= available {
        return Ok(());
    }
    let scale = (available as f64 / needed as f64).sqrt();
    let fit = |v: u32| ((f64::from(v) * scale).floor() as u32).max(1);
    Err(RenderError::FrameTooLarge {
        width,
        height,
        needed_mib: needed >> 20,
        available_mib: available >> 20,
        fit_w: fit(width),
        fit_h: fit(height),
    })
}

/// Renders scenes on one Vulkan device; caches SPIR-V per (scene, precision, variant) and
/// pipelines per (SPIR-V, scene data, workgroup size); with a cache folder also on disk.
pub struct VulkanRenderer {
    ctx: Context,
    spirv: Mutex<HashMap<SpirvKey, Arc<CompiledKernel>>>,
    /// The pipelines made of those kernels, per workgroup: a render of a known scene goes
    /// straight to its pipeline (the context would hash and compare the SPIR-V and the scene
    /// data, megabytes for large groups, on every render).
    pipelines: Mutex<HashMap<PipelineKey, Arc<GpuKernel>>>,
    cache_dir: Option<PathBuf>,
    cache_warning: Mutex<Option<String>>,
}

impl std::fmt::Debug for VulkanRenderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VulkanRenderer")
            .field("ctx", &self.ctx)
            .finish_non_exhaustive()
    }
}

impl VulkanRenderer {
    /// Opens a device.
    pub fn new(options: &GpuOptions) -> Result<VulkanRenderer> {
        Ok(Self::with_context(Context::new(options)?))
    }

    /// Renders on a context the caller made (for example [`Context::from_external`]).
    pub fn with_context(ctx: Context) -> VulkanRenderer {
        VulkanRenderer {
            ctx,
            spirv: Mutex::new(HashMap::new()),
            pipelines: Mutex::new(HashMap::new()),
            cache_dir: None,
            cache_warning: Mutex::new(None),
        }
    }

    /// Opens a device with a kernel cache folder (created if missing): compiled SPIR-V is kept
    /// in `dir/spirv/<hash>.spv` ([`spirv_cache_key`]) and the Vulkan pipeline cache in
    /// `dir/pipeline-cache.bin` (loaded now when it fits the device, saved after each new
    /// pipeline), so a later process renders the same scene without compiling it.
    /// `options.pipeline_cache_path` is replaced.
    pub fn with_cache_dir(options: &GpuOptions, dir: impl Into<PathBuf>) -> Result<VulkanRenderer> {
        let dir = dir.into();
        std::fs::create_dir_all(dir.join(SPIRV_CACHE_DIR)).map_err(|source| {
            RenderError::CacheDir {
                path: dir.clone(),
                source,
            }
        })?;
        let options = GpuOptions {
            pipeline_cache_path: Some(dir.join(PIPELINE_CACHE_FILE)),
            ..options.clone()
        };
        let mut r = Self::with_context(Context::new(&options)?);
        r.cache_dir = Some(dir);
        Ok(r)
    }

    /// The cache folder, when there is one.
    pub fn cache_dir(&self) -> Option<&Path> {
        self.cache_dir.as_deref()
    }

    /// The last problem writing the disk caches (they are an optimisation: a render does not
    /// fail because its kernel could not be saved).
    pub fn cache_warning(&self) -> Option<String> {
        self.cache_warning
            .lock()
            .expect("cache warning lock")
            .clone()
    }

    fn warn(&self, what: String) {
        *self.cache_warning.lock().expect("cache warning lock") = Some(what);
    }

    /// The device context.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Gives the context back (for teardown checks).
    pub fn into_context(self) -> Context {
        self.ctx
    }

    /// The kernel of a scene (SPIR-V and scene data), compiled once per (scene, precision,
    /// variant): from memory after the first time, else generated and taken from the disk
    /// cache when there is one and it holds this kernel, else compiled (and saved). Returns it
    /// with the time it took (zero from memory) and where it came from.
    pub fn compiled(
        &self,
        scene: &Scene,
        precision: Precision,
        variant: Variant,
    ) -> Result<(Arc<CompiledKernel>, Duration, KernelSource)> {
        self.compiled_as((scene.content_hash(), precision, variant), scene)
    }

    /// [`VulkanRenderer::compiled`] under its key.
    fn compiled_as(
        &self,
        key: SpirvKey,
        scene: &Scene,
    ) -> Result<(Arc<CompiledKernel>, Duration, KernelSource)> {
        let (_, precision, variant) = key;
        if let Some(k) = self.spirv.lock().expect("spirv cache lock").get(&key) {
            return Ok((k.clone(), Duration::ZERO, KernelSource::Memory));
        }
        let start = Instant::now();
        let analysis = scene.analyse();
        let kernel = codegen::generate(scene, &analysis, precision, variant);
        let file = self.cache_dir.as_ref().map(|d| {
            d.join(SPIRV_CACHE_DIR)
                .join(format!("{:016x}.spv", spirv_cache_key(&kernel)))
        });
        let cached = file
            .as_ref()
            .and_then(|f| std::fs::read(f).ok())
            .and_then(|bytes| gpu::spirv_words(&bytes).ok());
        let (spirv, source) = match cached {
            Some(words) => (words, KernelSource::Disk),
            None => {
                let words = codegen::compile(&kernel)?;
                if let Some(f) = &file {
                    let bytes: Vec<u8> = words.iter().flat_map(|w| w.to_le_bytes()).collect();
                    let written = crate::frame::output::write_file_atomic(f, &bytes);
                    if let Err(e) = written {
                        self.warn(format!("could not save SPIR-V to {}: {e}", f.display()));
                    }
                }
                (words, KernelSource::Compiled)
            }
        };
        let compiled = Arc::new(CompiledKernel {
            spirv,
            data: kernel.data,
            flags: codegen::runtime_flags(&analysis, scene),
        });
        let took = start.elapsed();
        self.spirv
            .lock()
            .expect("spirv cache lock")
            .insert(key, compiled.clone());
        Ok((compiled, took, source))
    }

    /// The pipeline of a scene's kernel for a workgroup size, with compile and pipeline times.
    pub fn prepare(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration)> {
        let (kernel, compile, pipeline, _) = self.prepare_with_source(scene, settings)?;
        Ok((kernel, compile, pipeline))
    }

    /// [`VulkanRenderer::prepare`], also saying where the SPIR-V came from.
    pub fn prepare_with_source(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration, KernelSource)> {
        let (kernel, compile, pipeline, source, _) = self.prepared(scene, settings)?;
        Ok((kernel, compile, pipeline, source))
    }

    /// [`VulkanRenderer::prepare_with_source`] with the kernel's `pc.flags`.
    fn prepared(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration, KernelSource, u32)> {
        if settings.precision == Precision::F64 && !self.ctx.info().shader_float64 {
            return Err(RenderError::Unsupported {
                device: self.ctx.info().name.clone(),
                what: "f64 needs shaderFloat64, which this device lacks (use --precision f32)"
                    .into(),
            });
        }
        let key = (scene.content_hash(), settings.precision, settings.variant);
        let (k, compile, source) = self.compiled_as(key, scene)?;
        let known = self
            .pipelines
            .lock()
            .expect("pipeline map lock")
            .get(&(key, settings.workgroup))
            .cloned();
        if let Some(kernel) = known {
            return Ok((kernel, compile, Duration::ZERO, source, k.flags));
        }
        let start = Instant::now();
        let before = self.ctx.kernel_count();
        let kernel = self
            .ctx
            .pipeline_with_data(&k.spirv, settings.workgroup, &k.data)?;
        let pipeline = if self.ctx.kernel_count() > before {
            let took = start.elapsed();
            if let Some(dir) = &self.cache_dir {
                let path = dir.join(PIPELINE_CACHE_FILE);
                if let Err(e) = self.ctx.save_pipeline_cache(&path) {
                    self.warn(format!("could not save the pipeline cache: {e}"));
                }
            }
            took
        } else {
            Duration::ZERO
        };
        self.pipelines
            .lock()
            .expect("pipeline map lock")
            .insert((key, settings.workgroup), kernel.clone());
        Ok((kernel, compile, pipeline, source, k.flags))
    }

    /// Renders a scene; `progress(tiles_done, tiles_total)` is called as tiles are read back.
    pub fn render(
        &self,
        scene: &Scene,
        width: u32,
        height: u32,
        settings: &VulkanSettings,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Rendered> {
        let start = Instant::now();
        check_frame_fits(width, height, None)?;
        let (kernel, compile, pipeline, source, flags) = self.prepared(scene, settings)?;
        let out = self
            .ctx
            .render(&kernel, width, height, &settings.dispatch(flags), progress)?;
        Ok(Rendered {
            frame: out.to_frame(),
            compile,
            pipeline,
            timing: Some(out.timing),
            wall: start.elapsed(),
            kernel_source: Some(source),
        })
    }
}

/// Renders a scene with the CPU reference, timed.
pub fn render_cpu(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    progress: &(dyn Fn(u32) + Sync),
) -> Rendered {
    let start = Instant::now();
    let frame = cpu::render(scene, width, height, precision, progress);
    Rendered {
        frame,
        compile: Duration::ZERO,
        pipeline: Duration::ZERO,
        timing: None,
        wall: start.elapsed(),
        kernel_source: None,
    }
}
