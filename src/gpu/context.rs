//! The [`Context`]: one device, its queue, allocator, pipeline cache and kernels.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use ash::vk;
use serde::Serialize;

use super::device::{
    self, DeviceFeature, DeviceInfo, DeviceSelector, DeviceShared, EnabledFeatures,
};
use super::dispatch::{self, FaultInjection, Output};
use super::error::Result;
use super::instance::{InstanceShared, ValidationLog, ValidationMessage};
use super::pipeline::{self, Kernel, PipelineCache, SceneData};
use super::pool::BufferPool;
use super::records::{FrameRender, GpuRender};
use super::target::TargetBuffer;
use super::tiles::{self, DispatchConfig, PlanLimits, TilePlan};
use super::timing::Timing;
use super::tracking::{LiveObjects, MemoryStats, ObjectKind};

/// Kernels by (hash of the SPIR-V and of the scene data chunks' lengths, workgroup): a bucket
/// holds every kernel of that key, told apart by their SPIR-V and scene data (the same SPIR-V
/// over data of the same lengths is a kernel of a large scene whose culling structures differ).
type KernelMap = HashMap<(u64, [u32; 2]), Vec<Arc<Kernel>>>;

/// How to create a [`Context`].
#[derive(Debug, Clone, PartialEq)]
pub struct GpuOptions {
    /// Which device; `None` picks the best-ranked one (discrete, integrated, virtual, CPU).
    pub device: Option<DeviceSelector>,
    /// Enable `VK_LAYER_KHRONOS_validation` and record its messages. The default is on when the
    /// environment variable `SDFMARCH_VALIDATION` is `1` (the test suite sets it for every
    /// process it starts), else off.
    pub validation: bool,
    /// How long to wait for one batch of tiles before giving up.
    pub fence_timeout: Duration,
    /// Prime the pipeline cache from this file when it exists and fits the device (see
    /// [`Context::save_pipeline_cache`]).
    pub pipeline_cache_path: Option<PathBuf>,
}

/// True when `SDFMARCH_VALIDATION=1` asks every context to enable validation.
pub fn validation_from_env() -> bool {
    std::env::var_os("SDFMARCH_VALIDATION").is_some_and(|v| v == "1")
}

impl Default for GpuOptions {
    fn default() -> Self {
        GpuOptions {
            device: None,
            validation: validation_from_env(),
            fence_timeout: Duration::from_secs(60),
            pipeline_cache_path: None,
        }
    }
}

/// A Vulkan device ready to run kernels. Renders wait only on their own fences; the device is
/// waited for idle only at teardown (and only when the context created it). The read-back
/// buffers of a render are kept for the next one (at most four, the largest; see
/// [`Context::release_buffers`]), so renders of a size rendered before allocate no device
/// memory.
pub struct Context {
    // Field order is drop order: kernels, cache and pooled buffers go before the device they
    // were made from.
    kernels: Mutex<KernelMap>,
    cache: PipelineCache,
    buffers: BufferPool,
    device: Arc<DeviceShared>,
    fence_timeout: Duration,
    fault: Mutex<Option<FaultInjection>>,
    log: ValidationLog,
    live: LiveObjects,
    /// What [`Context::loop_limit`] measured, once it has.
    pub(super) loop_limit: Mutex<Option<Option<u32>>>,
}

impl std::fmt::Debug for Context {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Context")
            .field("device", &self.device.info.name)
            .field("queue_family", &self.device.queue_family)
            .field("fence_timeout", &self.fence_timeout)
            .finish_non_exhaustive()
    }
}

impl Context {
    /// Creates an instance (Vulkan 1.1+; with the validation layer and a recording messenger if
    /// asked), selects a device, and creates a logical device with one compute queue, enabling
    /// `shaderFloat64`/`shaderInt64` where supported.
    pub fn new(options: &GpuOptions) -> Result<Context> {
        let live = LiveObjects::default();
        let instance = Arc::new(InstanceShared::create(options.validation, &live)?);
        let devices = device::enumerate(&instance.raw)?;
        let (physical, info) = device::select(&devices, options.device.as_ref())?;
        let (raw, enabled) = device::create_logical_device(&instance.raw, physical, &info)?;
        let family = info
            .queue_family
            .expect("selected devices have a compute queue");
        let log = instance.log.clone();
        let device = Arc::new(DeviceShared::new(
            instance,
            physical,
            raw,
            (family, 0),
            info,
            enabled,
            true,
            &live,
        )?);
        Self::finish(device, options, log, live)
    }

    /// The context of a device, with its pipeline cache.
    pub(super) fn finish(
        device: Arc<DeviceShared>,
        options: &GpuOptions,
        log: ValidationLog,
        live: LiveObjects,
    ) -> Result<Context> {
        let cache = PipelineCache::new(&device, options.pipeline_cache_path.as_deref())?;
        Ok(Context {
            kernels: Mutex::new(HashMap::new()),
            cache,
            buffers: BufferPool::default(),
            device,
            fence_timeout: options.fence_timeout,
            fault: Mutex::new(None),
            log,
            live,
            loop_limit: Mutex::new(None),
        })
    }

    /// The handle of the logical device.
    pub(super) fn device_handle(&self) -> vk::Device {
        self.device.raw.handle()
    }

    /// The device.
    pub fn info(&self) -> &DeviceInfo {
        &self.device.info
    }

    /// The shader features enabled on the device.
    pub fn enabled_features(&self) -> EnabledFeatures {
        self.device.enabled
    }

    /// `Ok` when kernels that need `feature` can run here: it is enabled on the device. Else
    /// [`super::GpuError::FeatureNotEnabled`] when the device supports it but it was not
    /// enabled (a device given to [`Context::from_external`] without it), or
    /// [`super::GpuError::MissingFeature`] when the device lacks it.
    pub fn require(&self, feature: DeviceFeature) -> Result<()> {
        self.device.require(feature)
    }

    /// Makes the next render fail as if the device had reported an error (see
    /// [`FaultInjection`]): a test hook for the error paths, which otherwise need a faulty device
    /// (feature `testing`).
    #[cfg(feature = "testing")]
    #[doc(hidden)]
    pub fn inject_fault(&self, fault: FaultInjection) {
        *self.fault.lock().expect("fault lock") = Some(fault);
    }

    /// The fence timeout of renders.
    pub fn fence_timeout(&self) -> Duration {
        self.fence_timeout
    }

    /// Every validation message recorded so far (empty without validation).
    pub fn validation_messages(&self) -> Vec<ValidationMessage> {
        self.log.messages()
    }

    /// A handle to the validation message store that outlives the context.
    pub fn validation_log(&self) -> ValidationLog {
        self.log.clone()
    }

    /// A handle to the object counters that outlives the context.
    pub fn live_objects(&self) -> LiveObjects {
        self.live.clone()
    }

    /// Buffer memory statistics so far.
    pub fn memory_stats(&self) -> MemoryStats {
        self.live.memory()
    }

    /// Frees the read-back buffers kept for later renders (the next render allocates its own
    /// again); returns their bytes. Buffers of renders running now go back to the pool when
    /// they end.
    pub fn release_buffers(&self) -> u64 {
        self.buffers.clear()
    }

    /// The read-back buffers kept for later renders, and their bytes.
    #[doc(hidden)]
    pub fn pooled_buffers(&self) -> (usize, u64) {
        self.buffers.held()
    }

    /// Bytes of pipeline cache data loaded from [`GpuOptions::pipeline_cache_path`] (0 when the
    /// file was absent or rejected).
    pub fn pipeline_cache_loaded_bytes(&self) -> usize {
        self.cache.loaded_bytes
    }

    /// Why the pipeline cache file was not used, when it existed but did not fit the device.
    pub fn pipeline_cache_rejected(&self) -> Option<&str> {
        self.cache.rejected.as_deref()
    }

    /// A problem of the pipeline cache file worth a warning: damaged (cut, altered, not a
    /// cache file: it was deleted, and is rebuilt) or unusable (a folder, unreadable); `None`
    /// when it was absent, used, or another device's.
    pub fn pipeline_cache_problem(&self) -> Option<&str> {
        self.cache.problem.as_deref()
    }

    /// Writes the pipeline cache to `path`, unless the file holds its data already (this
    /// context loaded it from there, or wrote it, and the driver added nothing since); returns
    /// the data's size in bytes and whether the file was written.
    pub fn save_pipeline_cache(&self, path: &Path) -> Result<(usize, bool)> {
        let _kernels = self.kernels.lock().unwrap_or_else(|e| e.into_inner());
        self.cache.save(&self.device, path)
    }

    /// The kernel of `spirv` with local size `workgroup` (specialization constants
    /// [`crate::abi::SPEC_LOCAL_SIZE_X`]/`_Y`), created on first use and cached per
    /// (SPIR-V hash, workgroup). The workgroup is checked against the device limits and the
    /// SPIR-V (entry point, spec constant ids, 64-bit capabilities) against the device before
    /// any Vulkan object is created.
    #[doc(hidden)]
    pub fn pipeline(&self, spirv: &[u32], workgroup: [u32; 2]) -> Result<Arc<Kernel>> {
        self.pipeline_with_data(spirv, workgroup, &SceneData::from([]))
    }

    /// [`Context::pipeline`] for a kernel that reads scene data ([`crate::codegen::Kernel::data`]:
    /// chunk `c` a read-only storage buffer at [`crate::abi::SCENE_DATA_FIRST_BINDING`] + `c`): the chunks
    /// are uploaded once, with the pipeline, and bound to every dispatch of it. Cached per
    /// (SPIR-V, data, workgroup); no chunks is [`Context::pipeline`]. The data is not hashed
    /// (megabytes of it took ~0.65 ms on a new kernel's critical path): the cache's key holds
    /// the chunks' lengths, and a kernel found under it is taken when its data is the same
    /// allocation or equal.
    #[doc(hidden)]
    pub fn pipeline_with_data(
        &self,
        spirv: &[u32],
        workgroup: [u32; 2],
        data: &SceneData,
    ) -> Result<Arc<Kernel>> {
        pipeline::validate_workgroup(&self.device.info, workgroup)?;
        let mut hash = crate::fnv::Fnv1a::resume(pipeline::spirv_hash(spirv));
        for chunk in data.iter() {
            hash.write(&(chunk.len() as u64).to_le_bytes());
        }
        let key = (hash.finish(), workgroup);
        let mut kernels = self.kernels.lock().unwrap_or_else(|e| e.into_inner());
        let same = |k: &Arc<Kernel>| {
            k.spirv() == spirv && (Arc::ptr_eq(k.scene_data(), data) || **k.scene_data() == **data)
        };
        if let Some(k) = kernels.get(&key).and_then(|b| b.iter().find(|k| same(k))) {
            return Ok(k.clone());
        }
        let kernel = Arc::new(pipeline::create_kernel(
            &self.device,
            self.cache.raw(),
            spirv,
            workgroup,
            data,
        )?);
        kernels.entry(key).or_default().push(kernel.clone());
        Ok(kernel)
    }

    /// Kernels created so far (distinct SPIR-V, scene data and workgroup).
    #[doc(hidden)]
    pub fn kernel_count(&self) -> usize {
        let kernels = self.kernels.lock().unwrap_or_else(|e| e.into_inner());
        kernels.values().map(Vec::len).sum()
    }

    /// The limits tile plans on this device use.
    #[doc(hidden)]
    pub fn plan_limits(&self) -> PlanLimits {
        PlanLimits::of(&self.device.info)
    }

    /// The plan [`Context::render`] would use.
    #[doc(hidden)]
    pub fn plan(
        &self,
        width: u32,
        height: u32,
        workgroup: [u32; 2],
        config: &DispatchConfig,
    ) -> Result<TilePlan> {
        tiles::plan_tiles(width, height, workgroup, config, &self.plan_limits())
    }

    /// Renders `kernel` over a `width`×`height` image in tiles and reads the records back.
    /// `progress(tiles_done, tiles_total)` is called after each batch is read back. The tile
    /// size and batching are checked before any work is submitted. A kernel writing colour
    /// records ([`Kernel::record_layout`]) is refused: render it into a frame
    /// ([`Context::render_frame`], [`Context::render_stream`]), whose surface channels it leaves
    /// empty.
    #[doc(hidden)]
    pub fn render(
        &self,
        kernel: &Kernel,
        width: u32,
        height: u32,
        config: &DispatchConfig,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<GpuRender> {
        self.dispatch(kernel, (width, height), config, Output::Host, progress)
            .map(|(r, _)| r)
    }

    /// [`Context::render`] into a [`crate::frame::Frame`]: each batch's records are decoded
    /// from the read-back buffers straight into the frame's channels (rows in parallel), so host
    /// memory holds the frame and no copy of the records; the frame equals
    /// [`GpuRender::to_frame`]'s of [`Context::render`] (a colour-record kernel's has no surface
    /// channels: [`crate::frame::Frame::colour_only`]).
    #[doc(hidden)]
    pub fn render_frame(
        &self,
        kernel: &Kernel,
        width: u32,
        height: u32,
        config: &DispatchConfig,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<FrameRender> {
        let (r, frame) = self.dispatch(kernel, (width, height), config, Output::Frame, progress)?;
        Ok(FrameRender {
            frame,
            plan: r.plan,
            timing: r.timing,
        })
    }

    /// Renders rows `rows` of a `width`×`height` image of `kernel` in tiles, handing each tile
    /// to `sink` as its batch is read back (the tiles of a batch in row-major order, batches in
    /// order): host memory holds the ring's read-back buffers and what `sink` keeps, never the
    /// frame. Pixels are those of the whole image's render (the kernel sees the image's size
    /// and each tile's place in it), so rows rendered apart and put together are the frame.
    /// `progress(tiles_done, tiles_total)` counts the tiles of `rows`.
    #[doc(hidden)]
    #[allow(clippy::too_many_arguments)] // the render's inputs, its rows and where they go
    pub fn render_stream(
        &self,
        kernel: &Kernel,
        width: u32,
        height: u32,
        rows: std::ops::Range<u32>,
        config: &DispatchConfig,
        sink: &mut dyn crate::frame::stream::TileSink,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Timing> {
        let out = self.dispatch(
            kernel,
            (width, height),
            config,
            Output::Stream {
                cols: 0..width,
                rows,
                sink,
            },
            progress,
        )?;
        Ok(out.0.timing)
    }

    /// [`Context::render_stream`] of one region of the image: the pixels of `region` of a
    /// `width`×`height` image, in tiles of `config.tile`, each handed to `sink` (at its place in
    /// the image) as it is read back. Pixels are those of the whole image's render: a
    /// multi-device render gives each device regions of one image.
    #[doc(hidden)]
    pub fn render_region(
        &self,
        kernel: &Kernel,
        (width, height): (u32, u32),
        region: super::TileRect,
        config: &DispatchConfig,
        sink: &mut dyn crate::frame::stream::TileSink,
    ) -> Result<Timing> {
        let out = self.dispatch(
            kernel,
            (width, height),
            config,
            Output::Stream {
                cols: region.x..region.x.saturating_add(region.w),
                rows: region.y..region.y.saturating_add(region.h),
                sink,
            },
            &mut |_, _| {},
        )?;
        Ok(out.0.timing)
    }

    /// [`dispatch::render`] on this context's device and buffer pool, with its fence timeout
    /// and the fault injected for the next render (taken).
    fn dispatch(
        &self,
        kernel: &Kernel,
        size: (u32, u32),
        config: &DispatchConfig,
        output: Output<'_>,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<(GpuRender, crate::frame::Frame)> {
        let fault = self.fault.lock().expect("fault lock").take();
        dispatch::render(
            &self.device,
            &self.buffers,
            kernel,
            size,
            config,
            output,
            (self.fence_timeout, fault),
            progress,
        )
    }

    /// [`Context::render`] into a buffer of the caller's instead of host memory: every tile's
    /// records are copied on the device into `target`, record `y * width + x` at byte
    /// `target.offset() + (y * width + x) * R`, `R` the bytes of the kernel's record
    /// ([`Kernel::record_layout`]: a [`crate::abi::PixelRecord`] of 48 bytes, or a
    /// [`crate::abi::ColourRecord`] of 16). When it returns, the copies are done and visible to later commands on
    /// the context's queue and to the host (for memory that is not host-coherent, invalidate
    /// before reading).
    /// Refused before any work when `target` belongs to another device or is too small.
    #[doc(hidden)]
    pub fn render_to_buffer(
        &self,
        kernel: &Kernel,
        width: u32,
        height: u32,
        config: &DispatchConfig,
        target: &TargetBuffer,
        progress: &mut dyn FnMut(usize, usize),
    ) -> Result<Timing> {
        let out = self.dispatch(
            kernel,
            (width, height),
            config,
            Output::Buffer(*target),
            progress,
        )?;
        Ok(out.0.timing)
    }
}

/// What was left after a context was dropped.
#[derive(Debug, Clone, Serialize)]
pub struct TeardownReport {
    /// Object kinds still alive, with counts (empty when everything was freed).
    pub leaked: Vec<(ObjectKind, i64)>,
    /// Validation messages of warning or error severity over the context's whole life,
    /// device and messenger teardown included.
    pub problems: Vec<ValidationMessage>,
    /// All validation messages recorded.
    pub messages: usize,
}

impl TeardownReport {
    /// No leaked objects and no validation warnings or errors.
    pub fn is_clean(&self) -> bool {
        self.leaked.is_empty() && self.problems.is_empty()
    }
}

impl std::fmt::Display for TeardownReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} leaked object kinds, {} validation problems of {} messages",
            self.leaked.len(),
            self.problems.len(),
            self.messages
        )?;
        for (k, n) in &self.leaked {
            write!(f, "\n  leaked {n} × {k:?}")?;
        }
        for m in &self.problems {
            write!(f, "\n  {m}")?;
        }
        Ok(())
    }
}

/// Drops a context and reports leaks and validation warnings/errors. The debug messenger is the
/// last object destroyed before the instance, so messages at device teardown are included.
/// Kernels still held elsewhere keep the device alive and show up as leaks.
pub fn teardown(ctx: Context) -> TeardownReport {
    let log = ctx.validation_log();
    let live = ctx.live_objects();
    drop(ctx);
    TeardownReport {
        leaked: live.leaked(),
        problems: log.problems(),
        messages: log.messages().len(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn send_sync<T: Send + Sync>() {}

    #[test]
    fn context_and_kernels_can_be_shared_across_threads() {
        send_sync::<Context>();
        send_sync::<Kernel>();
        send_sync::<GpuRender>();
        send_sync::<FrameRender>();
        send_sync::<ValidationLog>();
        send_sync::<LiveObjects>();
    }
}
