//! One entry point over the backends: compile a scene's kernel and render it on a Vulkan device,
//! or render it with the CPU reference, producing a [`Frame`] and the times it took.
//!
//! ```
//! use sdfmarch::render::{GpuOptions, KernelSource, VulkanRenderer, VulkanSettings};
//! use sdfmarch::scene::Scene;
//!
//! let renderer = VulkanRenderer::new(&GpuOptions::default()).expect("a Vulkan device");
//! let scene = Scene::seed();
//! let r = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! assert_eq!(r.frame.len(), 97 * 61);
//! // A second render of the same scene reuses the SPIR-V and the pipeline.
//! let again = renderer.render(&scene, 97, 61, &VulkanSettings::default(), &mut |_, _| {}).unwrap();
//! // (`compile` is then what finding it took: the scene's key.)
//! assert!(again.pipeline.is_zero() && again.warmup.is_zero());
//! assert_eq!(again.kernel_source, Some(KernelSource::Memory));
//! assert_eq!(again.frame, r.frame);
//! ```
//!
//! [`VulkanRenderer::with_cache_dir`] also keeps each kernel (SPIR-V, the plan's scene data and
//! flags) and the Vulkan pipeline cache on disk, so a render in a later process skips the plan,
//! the code generator and shaderc ([`KernelSource::Disk`]) and primes pipeline creation from the
//! saved cache.
//!
//! Files: `backend` (the one [`RenderBackend`] interface over both, [`CpuReference`]),
//! `settings` (the one [`Backend`], [`VulkanSettings`] and the one [`Variant`]), `cache`
//! (the kernel caches' keys and files), `limits` (host memory), `vulkan` ([`VulkanRenderer`]),
//! `cpu` ([`render_cpu`]), `diagnostics` (the kernels and CPU renders with the stability
//! report's per-pixel diagnostics), `kernels` (hand-written GLSL kernels and raw dispatches, for
//! the bench and the profile), `tuning` (the tuning cache). The reports and the command line
//! reach the devices and the code generator through this module only.

mod backend;
mod cache;
mod cpu;
#[doc(hidden)]
pub mod diagnostics;
mod kernels;
mod limits;
mod multi;
mod prune;
mod settings;
#[doc(hidden)]
pub mod tuning;
mod vulkan;

use std::time::Duration;

use crate::codegen;
use crate::frame::Frame;
use crate::gpu;
#[cfg(doc)]
use crate::scene::Scene;

pub use backend::{CpuReference, RenderBackend};
pub use cache::KernelSource;
#[doc(hidden)]
pub use cache::{
    CompiledKernel, MAX_KERNEL_ENTRY_BYTES, PIPELINE_CACHE_FILE, SPIRV_CACHE_DIR,
    kernel_cache_file, kernel_cache_key,
};
pub use cpu::{render_cpu, render_cpu_bands, render_cpu_with};
pub use kernels::CodegenError;
#[doc(hidden)]
pub use kernels::{
    after_version_line, builtin_uses, compile_glsl, compiler_startup, runtime_flags, source_kernel,
    source_with_record_layout,
};
#[doc(hidden)]
pub use limits::{HOST_BYTES_PER_PIXEL, available_host_memory, check_frame_fits};
pub use multi::{DeviceShare, MultiRendered, render_multi, same_driver};
pub use prune::{
    DEFAULT_KERNEL_CACHE_BYTES, KERNEL_CACHE_MAX_ENV, Pruned, STALE_TEMPORARY, kernel_cache_limit,
    prune_kernels,
};
#[doc(hidden)]
pub use settings::workgroup_note;
pub use settings::{Backend, VulkanSettings};
pub use vulkan::{KernelReadAhead, VulkanRenderer};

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
    /// The scene cannot be rendered in the requested precision ([`Scene::check_precision`]).
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// The device lacks what the render needs.
    #[error("device '{device}' cannot render this: {what}")]
    Unsupported {
        /// The device name.
        device: String,
        /// What is missing.
        what: String,
    },
    /// The kernel cache's bound is not a whole number of MiB ([`kernel_cache_limit`]).
    #[error(
        "{variable} is '{value}': expected a whole number of MiB, the most the kernel cache keeps"
    )]
    CacheLimit {
        /// The variable.
        variable: &'static str,
        /// Its value.
        value: String,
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
    /// One device of a multi-device render ([`render_multi`]) failed; the others were stopped.
    #[error("device {position} of the render, [{index}] {device}: {error}")]
    OnDevice {
        /// Its place in the render's device list (0-based).
        position: usize,
        /// Its index in `sdfmarch devices`.
        index: usize,
        /// Its name and driver.
        device: String,
        /// What went wrong.
        error: Box<RenderError>,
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

pub use crate::abi::{
    COLOUR_RECORD_BYTES, ColourRecord, PIXEL_RECORD_BYTES, PixelRecord, RecordLayout,
};
pub use crate::codegen::{SoftBuiltins, Variant};
// The device layer as the reports and the command line see it: they reach the GPU through
// this module only (tests/architecture.rs).
pub use crate::gpu::{
    Context, DeviceFeature, DeviceInfo, DeviceSelector, EnabledFeatures, ExternalDevice, GpuError,
    GpuOptions, Severity, TargetBuffer, TeardownReport, Timing, ValidationLog, ValidationMessage,
    driver_words, list_devices, teardown, validation_from_env,
};
#[doc(hidden)]
pub use crate::gpu::{
    DispatchConfig, FrameRender, GpuRender, Kernel, PROBE_ITERATIONS, TileRect, validate_workgroup,
};

/// A finished render into a buffer of the caller's ([`VulkanRenderer::render_to_buffer`]) or
/// into a sink ([`VulkanRenderer::render_stream`]), with its times.
#[derive(Debug, Clone)]
pub struct RenderedToBuffer {
    /// Scene → SPIR-V (codegen + shaderc); zero when the SPIR-V was cached.
    pub compile: Duration,
    /// SPIR-V → pipeline; zero when the pipeline was cached.
    pub pipeline: Duration,
    /// The driver's deferred compile: a new pipeline's warm-up dispatch over one workgroup
    /// before the render (zero when the pipeline was cached). Ready = compile + pipeline +
    /// warm-up.
    pub warmup: Duration,
    /// GPU times (timestamps) and host times of the dispatch.
    pub timing: Timing,
    /// Wall time of the whole render, compilation included.
    pub wall: Duration,
    /// Where the kernel's SPIR-V came from.
    pub kernel_source: KernelSource,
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
    /// The driver's deferred compile: a new pipeline's warm-up dispatch over one workgroup
    /// before the render (zero when the pipeline was cached). Ready = compile + pipeline +
    /// warm-up.
    pub warmup: Duration,
    /// GPU times (timestamps) and host times of the dispatch; `None` on the CPU backend.
    pub timing: Option<Timing>,
    /// Wall time of the whole render, compilation included.
    pub wall: Duration,
    /// Where the kernel's SPIR-V came from; `None` on the CPU backend.
    pub kernel_source: Option<KernelSource>,
}
