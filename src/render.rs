//! One entry point over the backends: compile a scene's kernel and render it on a Vulkan device,
//! or render it with the CPU reference, producing a [`Frame`] and the times it took.
//!
//! ```
//! use sdfmarch::gpu::GpuOptions;
//! use sdfmarch::render::{VulkanRenderer, VulkanSettings};
//! use sdfmarch::scene::Scene;
//!
//! let renderer = VulkanRenderer::new(&GpuOptions::default()).expect("a Vulkan device");
//! let scene = Scene::seed();
//! let r = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! assert_eq!(r.frame.len(), 97 * 61);
//! // A second render of the same scene reuses the SPIR-V and the pipeline.
//! let again = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! assert!(again.compile.is_zero() && again.pipeline.is_zero());
//! assert_eq!(again.frame, r.frame);
//! ```

use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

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
}

type SpirvKey = (u64, Precision, Variant);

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
/// pipelines per (SPIR-V, workgroup size).
pub struct VulkanRenderer {
    ctx: Context,
    spirv: Mutex<HashMap<SpirvKey, Arc<Vec<u32>>>>,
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
        }
    }

    /// The device context.
    pub fn context(&self) -> &Context {
        &self.ctx
    }

    /// Gives the context back (for teardown checks).
    pub fn into_context(self) -> Context {
        self.ctx
    }

    /// The SPIR-V of a scene's kernel, compiled once per (scene, precision, variant); returns
    /// the words and the compile time (zero on a cache hit).
    pub fn spirv(
        &self,
        scene: &Scene,
        precision: Precision,
        variant: Variant,
    ) -> Result<(Arc<Vec<u32>>, Duration)> {
        let key = (scene.content_hash(), precision, variant);
        if let Some(words) = self.spirv.lock().expect("spirv cache lock").get(&key) {
            return Ok((words.clone(), Duration::ZERO));
        }
        let start = Instant::now();
        let kernel = codegen::generate(scene, &scene.analyse(), precision, variant);
        let words = Arc::new(codegen::compile(&kernel)?);
        let took = start.elapsed();
        self.spirv
            .lock()
            .expect("spirv cache lock")
            .insert(key, words.clone());
        Ok((words, took))
    }

    /// The pipeline of a scene's kernel for a workgroup size, with compile and pipeline times.
    pub fn prepare(
        &self,
        scene: &Scene,
        settings: &VulkanSettings,
    ) -> Result<(Arc<GpuKernel>, Duration, Duration)> {
        if settings.precision == Precision::F64 && !self.ctx.info().shader_float64 {
            return Err(RenderError::Unsupported {
                device: self.ctx.info().name.clone(),
                what: "f64 needs shaderFloat64, which this device lacks (use --precision f32)"
                    .into(),
            });
        }
        let (words, compile) = self.spirv(scene, settings.precision, settings.variant)?;
        let start = Instant::now();
        let before = self.ctx.kernel_count();
        let kernel = self.ctx.pipeline(&words, settings.workgroup)?;
        let pipeline = if self.ctx.kernel_count() > before {
            start.elapsed()
        } else {
            Duration::ZERO
        };
        Ok((kernel, compile, pipeline))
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
        let (kernel, compile, pipeline) = self.prepare(scene, settings)?;
        let flags = codegen::runtime_flags(&scene.analyse(), scene);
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
    }
}
