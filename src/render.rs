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

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;

use crate::codegen::{self, Variant};
use crate::frame::Frame;
use crate::gpu::{self, Context, DispatchConfig, GpuOptions, Kernel as GpuKernel, Timing};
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
    /// The driver ended the kernel's loops before some pixels were done
    /// ([`crate::frame::Outcome::LoopLimit`]): the frame holds them, marked, not drawn.
    #[error(
        "{pixels} of {total} pixels were not computed on '{device}' ({driver}): {}; they are \
         marked 'loop limit' in the frame (outcome 3, magenta in the image). Render them with \
         the CPU reference (--backend cpu), or ask for less: fewer steps (max_steps), shadows or \
         AO samples, or fewer primitives in one union",
        limit_words(*limit, *lanes)
    )]
    LoopLimit {
        /// The device name.
        device: String,
        /// Driver name and information.
        driver: String,
        /// The iterations the driver lets one loop run ([`Context::loop_limit`]), when its
        /// probe found a limit.
        limit: Option<u32>,
        /// Pixels not computed.
        pixels: usize,
        /// Pixels in the frame.
        total: usize,
        /// The device's subgroup size: the invocations that share a limit on llvmpipe.
        lanes: u32,
    },
}

/// What [`RenderError::LoopLimit`] says of the driver's limit.
fn limit_words(limit: Option<u32>, lanes: u32) -> String {
    match limit {
        Some(n) => format!(
            "the driver ends a kernel's loops after {n} iterations (measured by a probe \
             dispatch; on llvmpipe all loops of a SIMD vector of {lanes} pixels of a row count \
             together) and these needed more (march steps times the distance function's loops, \
             plus normals, AO and shadows)"
        ),
        None => format!(
            "the driver ended the kernel's loops early, although its probe loop of {} iterations \
             ran to its end",
            gpu::PROBE_ITERATIONS
        ),
    }
}

/// Result of the render layer.
pub type Result<T, E = RenderError> = std::result::Result<T, E>;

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
    fn default() -> Self {
        VulkanSettings {
            precision: Precision::F32,
            variant: Variant::Specialised,
            workgroup: [8, 8],
            tile: [256, 256],
            tiles_per_batch: 4,
            in_flight: 2,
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
                    let written = crate::output::write_file_atomic(f, &bytes);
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

    /// [`RenderError::LoopLimit`] for a frame of this device with pixels the driver did not let
    /// the kernel finish ([`Frame::loop_limited`]), naming the device and its loop limit
    /// ([`Context::loop_limit`], probed on first use); `None` when every pixel was computed.
    pub fn loop_limit_error(&self, frame: &Frame) -> Option<RenderError> {
        let pixels = frame.loop_limited();
        if pixels == 0 {
            return None;
        }
        let info = self.ctx.info();
        Some(RenderError::LoopLimit {
            device: info.name.clone(),
            driver: format!("{} {}", info.driver_name, info.driver_info),
            limit: self.ctx.loop_limit().ok().flatten(),
            pixels,
            total: frame.len(),
            lanes: info.subgroup_size,
        })
    }

    /// Renders a scene; `progress(tiles_done, tiles_total)` is called as tiles are read back.
    /// Pixels the driver did not let the kernel finish come back as
    /// [`crate::frame::Outcome::LoopLimit`] ([`VulkanRenderer::loop_limit_error`] says so).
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
        let config = DispatchConfig {
            tile: settings.tile,
            tiles_per_batch: settings.tiles_per_batch,
            in_flight: settings.in_flight,
            flags,
        };
        let out = self.ctx.render(&kernel, width, height, &config, progress)?;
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

/// A note for a workgroup that leaves SIMD lanes idle on a device whose subgroups hold
/// `subgroup_size` invocations: one whose invocations are not a multiple of it, or, on a CPU
/// device (llvmpipe vectorises each workgroup row on its own), whose width is not. Such lanes
/// used to run the kernel on llvmpipe and spoil the picture; the kernel now keeps them out
/// (`shaders/driver_limits.glsl`), so the note is about speed only. `None` when no lane idles.
pub fn workgroup_note(
    device_type: &str,
    subgroup_size: u32,
    workgroup: [u32; 2],
) -> Option<String> {
    let [w, h] = workgroup;
    let s = subgroup_size;
    let idle = if device_type == "cpu" {
        s > 1 && w % s != 0
    } else {
        s > 1 && (w * h) % s != 0
    };
    idle.then(|| {
        format!(
            "workgroup {w}x{h} leaves SIMD lanes idle on this device (subgroups of {s}{}): \
             the kernel keeps them out of its work, so the image is the same, only slower",
            if device_type == "cpu" {
                ", one row at a time"
            } else {
                ""
            }
        )
    })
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
