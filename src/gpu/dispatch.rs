//! Tiled rendering: the tile plan (a pure function of the image, the configuration and the
//! device limits), and the dispatcher: tiles batched into command buffers, a ring of batches in
//! flight, each with its own read-back buffer, descriptor set, fence and command buffer.
//!
//! Device memory is bounded by the plan: `slots × tiles_per_batch × tile stride` bytes,
//! whatever the image size ([`TilePlan::max_device_bytes`]).

use std::ops::Range;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;
use serde::Serialize;

use super::device::{DeviceInfo, DeviceShared};
use super::error::{GpuError, Result, TileSite, VkContext};
use super::memory::ReadbackBuffer;
use super::object::Owned;
use super::pipeline::Kernel;
use super::timing::{self, TimestampLog, Timing};
use crate::abi::{PIXEL_RECORD_BYTES, PixelRecord, PushConstants};
use crate::frame::{Frame, Outcome};

/// A rectangle of pixels: one tile.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct TileRect {
    /// Left pixel.
    pub x: u32,
    /// Top pixel.
    pub y: u32,
    /// Width (edge tiles may be narrower than the nominal tile).
    pub w: u32,
    /// Height (edge tiles may be shorter).
    pub h: u32,
}

impl std::fmt::Display for TileRect {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "tile (x={}, y={}, w={}, h={})",
            self.x, self.y, self.w, self.h
        )
    }
}

/// How to split a render into tiles and batches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct DispatchConfig {
    /// Nominal tile size in pixels; clamped to the image (a tile larger than the image is the
    /// whole image). The workgroup size is the kernel's ([`Kernel::workgroup`]).
    pub tile: [u32; 2],
    /// Tiles recorded into one command buffer.
    pub tiles_per_batch: u32,
    /// Batches in flight at once (the ring size).
    pub in_flight: u32,
    /// Run-time feature flags passed to the kernel ([`crate::abi::flags`]).
    pub flags: u32,
}

impl Default for DispatchConfig {
    fn default() -> Self {
        DispatchConfig {
            tile: [256, 256],
            tiles_per_batch: 4,
            in_flight: 2,
            flags: 0,
        }
    }
}

/// A device error injected into a render, to test the error paths: when batch `batch` is
/// harvested, its fence wait reports `result` instead of waiting (the batch was really
/// submitted, so the render's clean-up runs exactly as after a real fault). Set with
/// [`crate::gpu::Context::inject_fault`]; used once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultInjection {
    /// The batch whose wait fails.
    pub batch: usize,
    /// The error the wait reports, e.g. `ERROR_DEVICE_LOST`, `ERROR_OUT_OF_DEVICE_MEMORY`,
    /// `TIMEOUT`.
    pub result: vk::Result,
}

/// The device limits a plan depends on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct PlanLimits {
    /// `minStorageBufferOffsetAlignment` (a power of two).
    pub min_storage_buffer_offset_alignment: u64,
    /// `maxStorageBufferRange`.
    pub max_storage_buffer_range: u32,
    /// `maxComputeWorkGroupCount`.
    pub max_compute_work_group_count: [u32; 3],
}

impl PlanLimits {
    /// The worst limits the Vulkan specification allows (a plan valid for every device).
    pub const VULKAN_MINIMUM: PlanLimits = PlanLimits {
        min_storage_buffer_offset_alignment: 256,
        max_storage_buffer_range: 1 << 27,
        max_compute_work_group_count: [65535; 3],
    };

    /// The limits of a device.
    pub fn of(info: &DeviceInfo) -> PlanLimits {
        PlanLimits {
            min_storage_buffer_offset_alignment: info.min_storage_buffer_offset_alignment.max(1),
            max_storage_buffer_range: info.max_storage_buffer_range,
            max_compute_work_group_count: info.max_compute_work_group_count,
        }
    }
}

/// The tiles and batches of a render, and the device memory they need.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct TilePlan {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// Nominal tile size after clamping to the image.
    pub tile: [u32; 2],
    /// Workgroup size.
    pub workgroup: [u32; 2],
    /// Tiles per row.
    pub tiles_x: u32,
    /// Tile rows.
    pub tiles_y: u32,
    /// Number of tiles.
    pub tiles: usize,
    /// Tiles per batch (command buffer), at most `tiles`.
    pub tiles_per_batch: u32,
    /// Number of batches.
    pub batches: usize,
    /// Batches in flight (ring slots), at most `batches`.
    pub slots: u32,
    /// Bytes of records of a nominal tile.
    pub tile_bytes: u64,
    /// Distance between tiles in a slot's buffer (`tile_bytes` aligned to
    /// `minStorageBufferOffsetAlignment`).
    pub tile_stride: u64,
    /// Bytes of one slot's read-back buffer.
    pub slot_bytes: u64,
}

fn div_ceil(a: u32, b: u32) -> u32 {
    a.div_ceil(b)
}

/// Plans a render: validates the sizes (before any work) and splits the image into tiles.
pub fn plan_tiles(
    width: u32,
    height: u32,
    workgroup: [u32; 2],
    config: &DispatchConfig,
    limits: &PlanLimits,
) -> Result<TilePlan> {
    if width == 0 || height == 0 {
        return Err(GpuError::InvalidDispatch(format!(
            "image size {width}×{height}: width and height must be at least 1"
        )));
    }
    let [tw, th] = config.tile;
    if tw == 0 || th == 0 {
        return Err(GpuError::InvalidTile {
            tile: config.tile,
            reason: "width and height must be at least 1".into(),
        });
    }
    if workgroup[0] == 0 || workgroup[1] == 0 {
        return Err(GpuError::InvalidWorkgroup {
            workgroup,
            reason: "width and height must be at least 1".into(),
        });
    }
    if config.tiles_per_batch == 0 {
        return Err(GpuError::InvalidDispatch(
            "tiles_per_batch must be at least 1".into(),
        ));
    }
    if config.in_flight == 0 {
        return Err(GpuError::InvalidDispatch(
            "in_flight must be at least 1".into(),
        ));
    }
    let tile = [tw.min(width), th.min(height)];
    let tile_bytes = u64::from(tile[0]) * u64::from(tile[1]) * PIXEL_RECORD_BYTES;
    if tile_bytes > u64::from(limits.max_storage_buffer_range) {
        return Err(GpuError::InvalidTile {
            tile: config.tile,
            reason: format!(
                "{}×{} records of {PIXEL_RECORD_BYTES} bytes = {tile_bytes} bytes exceed \
                 maxStorageBufferRange = {}; the largest square tile that fits is {fit}×{fit}",
                tile[0],
                tile[1],
                limits.max_storage_buffer_range,
                fit = ((f64::from(limits.max_storage_buffer_range) / PIXEL_RECORD_BYTES as f64)
                    .sqrt()
                    .floor() as u32)
                    .max(1)
            ),
        });
    }
    let groups = [
        div_ceil(tile[0], workgroup[0]),
        div_ceil(tile[1], workgroup[1]),
    ];
    for (axis, &n) in groups.iter().enumerate() {
        if n > limits.max_compute_work_group_count[axis] {
            return Err(GpuError::InvalidTile {
                tile: config.tile,
                reason: format!(
                    "{n} workgroups along axis {axis} exceed maxComputeWorkGroupCount[{axis}] = {}; \
                     use a smaller tile or a larger workgroup",
                    limits.max_compute_work_group_count[axis]
                ),
            });
        }
    }
    let tiles_x = div_ceil(width, tile[0]);
    let tiles_y = div_ceil(height, tile[1]);
    let tiles = tiles_x as usize * tiles_y as usize;
    let tiles_per_batch = config
        .tiles_per_batch
        .min(u32::try_from(tiles).unwrap_or(u32::MAX));
    let batches = tiles.div_ceil(tiles_per_batch as usize);
    let slots = config
        .in_flight
        .min(u32::try_from(batches).unwrap_or(u32::MAX));
    let align = limits.min_storage_buffer_offset_alignment.max(1);
    let tile_stride = tile_bytes.div_ceil(align) * align;
    let last_offset = tile_stride * u64::from(tiles_per_batch - 1);
    if last_offset > u64::from(u32::MAX) {
        return Err(GpuError::InvalidDispatch(format!(
            "{tiles_per_batch} tiles per batch of {tile_stride} bytes do not fit 32-bit buffer \
             offsets; use fewer tiles per batch"
        )));
    }
    Ok(TilePlan {
        width,
        height,
        tile,
        workgroup,
        tiles_x,
        tiles_y,
        tiles,
        tiles_per_batch,
        batches,
        slots,
        tile_bytes,
        tile_stride,
        slot_bytes: tile_stride * u64::from(tiles_per_batch),
    })
}

/// The device memory (read-back buffer bytes) a render of `width`×`height` holds at most.
pub fn max_device_bytes(
    width: u32,
    height: u32,
    workgroup: [u32; 2],
    config: &DispatchConfig,
    limits: &PlanLimits,
) -> Result<u64> {
    Ok(plan_tiles(width, height, workgroup, config, limits)?.max_device_bytes())
}

impl TilePlan {
    /// The rectangle of tile `i` (row-major over the tile grid).
    pub fn tile_rect(&self, i: usize) -> TileRect {
        let tx = (i % self.tiles_x as usize) as u32;
        let ty = (i / self.tiles_x as usize) as u32;
        let x = tx * self.tile[0];
        let y = ty * self.tile[1];
        TileRect {
            x,
            y,
            w: self.tile[0].min(self.width - x),
            h: self.tile[1].min(self.height - y),
        }
    }

    /// The tiles of batch `b`.
    pub fn batch_tiles(&self, b: usize) -> Range<usize> {
        let n = self.tiles_per_batch as usize;
        b * n..((b + 1) * n).min(self.tiles)
    }

    /// Workgroups dispatched for a tile.
    pub fn groups(&self, rect: TileRect) -> [u32; 2] {
        [
            div_ceil(rect.w, self.workgroup[0]),
            div_ceil(rect.h, self.workgroup[1]),
        ]
    }

    /// Most bytes of read-back buffers alive at once: one buffer per ring slot.
    pub fn max_device_bytes(&self) -> u64 {
        self.slot_bytes * u64::from(self.slots)
    }

    fn site(&self, batch: usize) -> TileSite {
        let r = self.batch_tiles(batch);
        TileSite {
            tile: self.tile_rect(r.start),
            batch,
            tiles_in_batch: r.len() as u32,
        }
    }
}

/// A finished render: the records of the whole image and its times.
#[derive(Debug, Clone, PartialEq)]
pub struct GpuRender {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// One record per pixel, row-major from the top-left pixel.
    pub records: Vec<PixelRecord>,
    /// The plan it was rendered with.
    pub plan: TilePlan,
    /// Times.
    pub timing: Timing,
}

impl GpuRender {
    /// The records as a [`Frame`].
    pub fn to_frame(&self) -> Frame {
        let mut f = Frame::new(self.width, self.height);
        for (i, r) in self.records.iter().enumerate() {
            f.color[i] = r.rgba;
            f.depth[i] = r.t;
            f.steps[i] = r.steps;
            f.material[i] = r.material;
            // A code the ABI does not define (a kernel bug) reads as out of steps, as it always did.
            f.outcome[i] = Outcome::from_code(r.outcome).unwrap_or(Outcome::MaxSteps);
        }
        f
    }
}

fn decode_record(c: &[u8]) -> PixelRecord {
    let w = |i: usize| u32::from_le_bytes([c[i * 4], c[i * 4 + 1], c[i * 4 + 2], c[i * 4 + 3]]);
    PixelRecord {
        rgba: [
            f32::from_bits(w(0)),
            f32::from_bits(w(1)),
            f32::from_bits(w(2)),
            f32::from_bits(w(3)),
        ],
        t: f32::from_bits(w(4)),
        steps: w(5),
        material: w(6),
        outcome: w(7),
    }
}

/// Copies a tile's records (row stride = tile width, as the ABI says) into the frame.
fn copy_tile(bytes: &[u8], rect: TileRect, width: u32, records: &mut [PixelRecord]) {
    let rb = PIXEL_RECORD_BYTES as usize;
    let row_bytes = rect.w as usize * rb;
    for r in 0..rect.h as usize {
        let src = &bytes[r * row_bytes..(r + 1) * row_bytes];
        let start = (rect.y as usize + r) * width as usize + rect.x as usize;
        let dst = &mut records[start..start + rect.w as usize];
        for (d, c) in dst.iter_mut().zip(src.chunks_exact(rb)) {
            *d = decode_record(c);
        }
    }
}

/// One ring slot: everything a batch in flight owns.
struct Slot {
    buffer: ReadbackBuffer,
    set: vk::DescriptorSet,
    cmd: vk::CommandBuffer,
    fence: Owned<vk::Fence>,
    /// The batch submitted with this slot and not yet harvested.
    pending: Option<usize>,
}

/// The objects of one render. Dropping it first waits until the GPU no longer uses any of them
/// (only on error paths is anything still pending), then destroys slots before pools.
struct Resources {
    slots: Vec<Slot>,
    query_pool: Option<Owned<vk::QueryPool>>,
    descriptor_pool: Owned<vk::DescriptorPool>,
    command_pool: Owned<vk::CommandPool>,
    device: Arc<DeviceShared>,
}

impl Drop for Resources {
    fn drop(&mut self) {
        if self.slots.iter().any(|s| s.pending.is_some()) {
            // Failed render: make sure the GPU is done with our buffers before destroying them.
            // This is teardown of the render, not the render loop. After a device loss the
            // wait returns at once and destroying the objects is allowed.
            let queue = self.device.queue();
            // SAFETY: the queue is locked (external synchronisation).
            let _ = unsafe { self.device.raw.queue_wait_idle(*queue) };
        }
    }
}

struct Dispatcher<'a> {
    device: &'a Arc<DeviceShared>,
    kernel: &'a Kernel,
    plan: &'a TilePlan,
    flags: u32,
    timeout: Duration,
    fault: Option<FaultInjection>,
    res: Resources,
    records: Vec<PixelRecord>,
    timestamps: Option<TimestampLog>,
    tiles_done: usize,
    fence_wait: Duration,
    readback: Duration,
    setup: Duration,
}

impl Dispatcher<'_> {
    fn timeout_ns(&self) -> u64 {
        u64::try_from(self.timeout.as_nanos()).unwrap_or(u64::MAX)
    }

    /// Creates the resources of ring slot `s` for its first batch `b`.
    fn new_slot(&mut self, b: usize) -> Result<()> {
        let t0 = Instant::now();
        let d = &self.device.raw;
        let site = self.plan.site(b);
        let timeout = self.timeout;
        let vk_err = |call, r| site.vk(call, r, timeout);
        let s = self.res.slots.len();
        let buffer = ReadbackBuffer::new(
            self.device,
            self.plan.slot_bytes,
            &format!("sdfmarch tile records, slot {s}"),
            site,
            self.timeout,
        )?;
        // SAFETY: valid create info on a live device.
        let fence = unsafe { d.create_fence(&vk::FenceCreateInfo::default(), None) }
            .map_err(|r| vk_err("vkCreateFence", r))?;
        let fence = Owned::new(self.device, fence);
        let layouts = [self.kernel.set_layout()];
        // SAFETY: the pool was sized for one set per slot and is only used by this thread.
        let set = unsafe {
            d.allocate_descriptor_sets(
                &vk::DescriptorSetAllocateInfo::default()
                    .descriptor_pool(self.res.descriptor_pool.raw())
                    .set_layouts(&layouts),
            )
        }
        .map_err(|r| vk_err("vkAllocateDescriptorSets", r))?[0];
        let buffer_info = [vk::DescriptorBufferInfo {
            buffer: buffer.raw(),
            offset: 0,
            range: self.plan.tile_bytes,
        }];
        let write = vk::WriteDescriptorSet::default()
            .dst_set(set)
            .dst_binding(0)
            .descriptor_type(vk::DescriptorType::STORAGE_BUFFER_DYNAMIC)
            .buffer_info(&buffer_info);
        let data_info: Vec<[vk::DescriptorBufferInfo; 1]> = match self.kernel.data_buffer() {
            None => Vec::new(),
            Some((buffer, ranges)) => ranges
                .iter()
                .map(|&(offset, range)| {
                    [vk::DescriptorBufferInfo {
                        buffer,
                        offset,
                        range,
                    }]
                })
                .collect(),
        };
        let mut writes = vec![write];
        for (c, info) in data_info.iter().enumerate() {
            writes.push(
                vk::WriteDescriptorSet::default()
                    .dst_set(set)
                    .dst_binding(crate::abi::SCENE_DATA_FIRST_BINDING + c as u32)
                    .descriptor_type(vk::DescriptorType::STORAGE_BUFFER)
                    .buffer_info(info),
            );
        }
        // SAFETY: the set is new and not in use; the buffers are live (the scene data buffer
        // lives as long as the kernel) and the ranges lie within them.
        unsafe { d.update_descriptor_sets(&writes, &[]) };
        // SAFETY: the pool belongs to this device and is only used by this thread.
        let cmd = unsafe {
            d.allocate_command_buffers(
                &vk::CommandBufferAllocateInfo::default()
                    .command_pool(self.res.command_pool.raw())
                    .level(vk::CommandBufferLevel::PRIMARY)
                    .command_buffer_count(1),
            )
        }
        .map_err(|r| vk_err("vkAllocateCommandBuffers", r))?[0];
        self.res.slots.push(Slot {
            buffer,
            set,
            cmd,
            fence,
            pending: None,
        });
        self.setup += t0.elapsed();
        Ok(())
    }

    /// Records and submits batch `b` on slot `b % slots` (whose previous batch is harvested).
    fn submit(&mut self, b: usize) -> Result<()> {
        let plan = self.plan;
        let d = &self.device.raw;
        let site = plan.site(b);
        let timeout = self.timeout;
        let vk_err = |call, r| site.vk(call, r, timeout);
        let s = b % plan.slots as usize;
        let slot = &self.res.slots[s];
        let cmd = slot.cmd;
        let tiles = plan.batch_tiles(b);
        let n = tiles.len() as u32;
        let query_base = s as u32 * plan.tiles_per_batch * 2;
        let begin = vk::CommandBufferBeginInfo::default()
            .flags(vk::CommandBufferUsageFlags::ONE_TIME_SUBMIT);
        // SAFETY: the command buffer's previous submission (if any) has completed (its fence
        // was waited for in `harvest`), and the pool allows resetting single buffers.
        unsafe { d.begin_command_buffer(cmd, &begin) }
            .map_err(|r| vk_err("vkBeginCommandBuffer", r))?;
        // SAFETY: recording only; every handle is a live object of this device; the
        // descriptor set holds the slot's buffer with a range of one nominal tile; dynamic offsets
        // are multiples of minStorageBufferOffsetAlignment within the buffer (see `plan_tiles`);
        // the push constants match the pipeline layout's range; queries are reset before they are
        // written; the group counts were checked against maxComputeWorkGroupCount.
        unsafe {
            if let Some(pool) = &self.res.query_pool {
                d.cmd_reset_query_pool(cmd, pool.raw(), query_base, n * 2);
            }
            d.cmd_bind_pipeline(cmd, vk::PipelineBindPoint::COMPUTE, self.kernel.pipeline());
            for (k, i) in tiles.clone().enumerate() {
                let rect = plan.tile_rect(i);
                let offset = (plan.tile_stride * k as u64) as u32;
                d.cmd_bind_descriptor_sets(
                    cmd,
                    vk::PipelineBindPoint::COMPUTE,
                    self.kernel.layout(),
                    0,
                    &[slot.set],
                    &[offset],
                );
                let push = PushConstants {
                    tile_origin: [rect.x, rect.y],
                    tile_size: [rect.w, rect.h],
                    image_size: [plan.width, plan.height],
                    flags: self.flags,
                    pad: 0,
                };
                d.cmd_push_constants(
                    cmd,
                    self.kernel.layout(),
                    vk::ShaderStageFlags::COMPUTE,
                    0,
                    &push.to_bytes(),
                );
                let q = query_base + 2 * k as u32;
                if let Some(pool) = &self.res.query_pool {
                    d.cmd_write_timestamp(cmd, vk::PipelineStageFlags::TOP_OF_PIPE, pool.raw(), q);
                }
                let [gx, gy] = plan.groups(rect);
                d.cmd_dispatch(cmd, gx, gy, 1);
                if let Some(pool) = &self.res.query_pool {
                    d.cmd_write_timestamp(
                        cmd,
                        vk::PipelineStageFlags::COMPUTE_SHADER,
                        pool.raw(),
                        q + 1,
                    );
                }
            }
            // Shader writes → host reads of the records (made available by the fence signal).
            let barrier = vk::MemoryBarrier::default()
                .src_access_mask(vk::AccessFlags::SHADER_WRITE)
                .dst_access_mask(vk::AccessFlags::HOST_READ);
            d.cmd_pipeline_barrier(
                cmd,
                vk::PipelineStageFlags::COMPUTE_SHADER,
                vk::PipelineStageFlags::HOST,
                vk::DependencyFlags::empty(),
                &[barrier],
                &[],
                &[],
            );
        }
        // SAFETY: the command buffer is in the recording state.
        unsafe { d.end_command_buffer(cmd) }.map_err(|r| vk_err("vkEndCommandBuffer", r))?;
        let cmds = [cmd];
        let submit = vk::SubmitInfo::default().command_buffers(&cmds);
        {
            let queue = self.device.queue();
            // SAFETY: the queue is locked; the command buffer is executable and not pending; the
            // fence is unsignalled (new, or reset in `harvest`) and not in use by another submit.
            unsafe { d.queue_submit(*queue, &[submit], slot.fence.raw()) }
                .map_err(|r| vk_err("vkQueueSubmit", r))?;
        }
        self.res.slots[s].pending = Some(b);
        Ok(())
    }

    /// Waits for batch `b`, copies its records into the frame and reads its timestamps.
    fn harvest(&mut self, b: usize, progress: &mut dyn FnMut(usize, usize)) -> Result<()> {
        let plan = self.plan;
        let site = plan.site(b);
        let timeout = self.timeout;
        let timeout_ns = self.timeout_ns();
        let vk_err = |call, r| site.vk(call, r, timeout);
        let s = b % plan.slots as usize;
        let d = &self.device.raw;
        if let Some(f) = self.fault.filter(|f| f.batch == b) {
            return Err(vk_err("vkWaitForFences", f.result));
        }
        let slot = &mut self.res.slots[s];
        debug_assert_eq!(slot.pending, Some(b));
        let fences = [slot.fence.raw()];
        let t0 = Instant::now();
        // SAFETY: the fence is live and was submitted with batch `b`.
        unsafe { d.wait_for_fences(&fences, true, timeout_ns) }
            .map_err(|r| vk_err("vkWaitForFences", r))?;
        self.fence_wait += t0.elapsed();
        slot.pending = None;
        // SAFETY: the fence has signalled and no submission uses it any more.
        unsafe { d.reset_fences(&fences) }.map_err(|r| vk_err("vkResetFences", r))?;
        let t1 = Instant::now();
        slot.buffer.invalidate()?;
        let bytes = slot
            .buffer
            .mapped()
            .expect("read-back buffers are mapped (checked at creation)");
        let tiles = plan.batch_tiles(b);
        for (k, i) in tiles.clone().enumerate() {
            let off = (plan.tile_stride * k as u64) as usize;
            copy_tile(
                &bytes[off..],
                plan.tile_rect(i),
                plan.width,
                &mut self.records,
            );
        }
        if let (Some(pool), Some(log)) = (&self.res.query_pool, &mut self.timestamps) {
            let mut ticks = vec![0u64; tiles.len() * 2];
            let base = s as u32 * plan.tiles_per_batch * 2;
            timing::read_timestamps(self.device, pool.raw(), base, &mut ticks)
                .map_err(|r| vk_err("vkGetQueryPoolResults", r))?;
            for (k, i) in tiles.clone().enumerate() {
                log.record(i, ticks[2 * k], ticks[2 * k + 1]);
            }
        }
        self.readback += t1.elapsed();
        self.tiles_done += tiles.len();
        progress(self.tiles_done, plan.tiles);
        Ok(())
    }
}

/// Renders `kernel` over a `width`×`height` image, tile by tile.
#[allow(clippy::too_many_arguments)] // crate-internal; Context::render is the public entry point
pub(crate) fn render(
    device: &Arc<DeviceShared>,
    kernel: &Kernel,
    width: u32,
    height: u32,
    config: &DispatchConfig,
    timeout: Duration,
    fault: Option<FaultInjection>,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<GpuRender> {
    let start = Instant::now();
    if !Arc::ptr_eq(&kernel.device, device) {
        return Err(GpuError::ForeignKernel);
    }
    let plan = plan_tiles(
        width,
        height,
        kernel.workgroup(),
        config,
        &PlanLimits::of(&device.info),
    )?;
    let d = &device.raw;
    let pool_info = vk::CommandPoolCreateInfo::default()
        .flags(vk::CommandPoolCreateFlags::RESET_COMMAND_BUFFER)
        .queue_family_index(device.queue_family);
    // SAFETY: valid create info for the device's compute queue family.
    let command_pool = unsafe { d.create_command_pool(&pool_info, None) };
    let command_pool = Owned::new(device, command_pool.vk("vkCreateCommandPool")?);
    let chunks = kernel.data_buffer().map_or(0, |(_, r)| r.len() as u32);
    let sizes = [
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER_DYNAMIC,
            descriptor_count: plan.slots,
        },
        vk::DescriptorPoolSize {
            ty: vk::DescriptorType::STORAGE_BUFFER,
            descriptor_count: plan.slots * chunks.max(1),
        },
    ];
    let sizes = &sizes[..if chunks > 0 { 2 } else { 1 }];
    // SAFETY: valid create info (one set per slot).
    let descriptor_pool = unsafe {
        d.create_descriptor_pool(
            &vk::DescriptorPoolCreateInfo::default()
                .max_sets(plan.slots)
                .pool_sizes(sizes),
            None,
        )
    }
    .vk("vkCreateDescriptorPool")?;
    let descriptor_pool = Owned::new(device, descriptor_pool);
    let query_pool = if device.info.timestamps {
        Some(timing::create_query_pool(
            device,
            plan.slots * plan.tiles_per_batch * 2,
        )?)
    } else {
        None
    };
    let timestamps = device.info.timestamps.then(|| {
        TimestampLog::new(
            plan.tiles,
            device.info.timestamp_valid_bits,
            device.info.timestamp_period_ns,
        )
    });
    let mut disp = Dispatcher {
        device,
        kernel,
        plan: &plan,
        flags: config.flags,
        timeout,
        fault,
        res: Resources {
            slots: Vec::with_capacity(plan.slots as usize),
            query_pool,
            descriptor_pool,
            command_pool,
            device: device.clone(),
        },
        records: vec![PixelRecord::default(); width as usize * height as usize],
        timestamps,
        tiles_done: 0,
        fence_wait: Duration::ZERO,
        readback: Duration::ZERO,
        setup: start.elapsed(),
    };
    let slots = plan.slots as usize;
    for b in 0..plan.batches {
        let s = b % slots;
        if s == disp.res.slots.len() {
            disp.new_slot(b)?;
        } else if let Some(prev) = disp.res.slots[s].pending {
            disp.harvest(prev, progress)?;
        }
        disp.submit(b)?;
    }
    for b in plan.batches.saturating_sub(slots)..plan.batches {
        disp.harvest(b, progress)?;
    }
    let (tile_ns, gpu_sum_ns, gpu_span_ns) = match disp.timestamps.take() {
        Some(log) => {
            let (t, sum, span) = log.finish();
            (Some(t), Some(sum), Some(span))
        }
        None => (None, None, None),
    };
    let timing = Timing {
        tile_ns,
        gpu_sum_ns,
        gpu_span_ns,
        wall: Duration::ZERO,
        setup: disp.setup,
        fence_wait: disp.fence_wait,
        readback: disp.readback,
        tiles: plan.tiles,
        batches: plan.batches,
    };
    let records = std::mem::take(&mut disp.records);
    drop(disp);
    let mut out = GpuRender {
        width,
        height,
        records,
        plan,
        timing,
    };
    out.timing.wall = start.elapsed();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_covers_image_once() {
        let cfg = DispatchConfig {
            tile: [13, 7],
            tiles_per_batch: 3,
            in_flight: 2,
            flags: 0,
        };
        let p = plan_tiles(97, 61, [8, 8], &cfg, &PlanLimits::VULKAN_MINIMUM).unwrap();
        let mut covered = vec![0u8; 97 * 61];
        for i in 0..p.tiles {
            let r = p.tile_rect(i);
            for y in r.y..r.y + r.h {
                for x in r.x..r.x + r.w {
                    covered[(y * 97 + x) as usize] += 1;
                }
            }
        }
        assert!(covered.iter().all(|&c| c == 1));
        let batched: usize = (0..p.batches).map(|b| p.batch_tiles(b).len()).sum();
        assert_eq!(batched, p.tiles);
    }
}
