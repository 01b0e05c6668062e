//! Tiled rendering: the dispatcher of a [`TilePlan`] (`tiles.rs`): tiles batched into command
//! buffers, a ring of batches in flight, each with its own read-back buffer, descriptor set,
//! fence and command buffer.
//!
//! Device memory is bounded by the plan: `slots × tiles_per_batch × tile stride` bytes,
//! whatever the image size ([`TilePlan::max_device_bytes`]). The read-back buffers come from
//! the context's [`BufferPool`] and go back to it when the render ends well, so a render of a
//! size the context rendered before allocates no device memory; host memory is the output's
//! (the records, or the frame decoded from the buffers directly, or one tile frame reused for
//! a stream's tiles).

use std::ops::Range;
use std::sync::Arc;
use std::time::{Duration, Instant};

use ash::vk;

use super::device::DeviceShared;
use super::error::{GpuError, Result, VkContext};
use super::memory::ReadbackBuffer;
use super::object::Owned;
use super::pipeline::Kernel;
use super::pool::BufferPool;
use super::records::{self, GpuRender, copy_tile, decode_tiles};
use super::rect::TileRect;
use super::target::TargetBuffer;
use super::tiles::{DispatchConfig, PlanLimits, TilePlan, plan_tiles_for};
use super::timing::{self, TimestampLog, Timing};
use crate::abi::{PixelRecord, PushConstants, RecordLayout};
use crate::frame::Frame;
use crate::frame::stream::TileSink;

/// A device error injected into a render, to test the error paths: when batch `batch` is
/// harvested, its fence wait reports `result` instead of waiting (the batch was really
/// submitted, so the render's clean-up runs exactly as after a real fault). Set with
/// `Context::inject_fault` (feature `testing`); used once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FaultInjection {
    /// The batch whose wait fails.
    pub batch: usize,
    /// The error the wait reports, e.g. `ERROR_DEVICE_LOST`, `ERROR_OUT_OF_DEVICE_MEMORY`,
    /// `TIMEOUT`.
    pub result: vk::Result,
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

/// Where a render's records go.
pub(crate) enum Output<'s> {
    /// Read back into host memory ([`GpuRender::records`]).
    Host,
    /// Read back and decoded into the channels of a frame ([`FrameRender::frame`]), with no
    /// records kept besides.
    Frame,
    /// Copied on the device into a buffer of the caller's.
    Buffer(TargetBuffer),
    /// Columns `cols` of rows `rows` of the image only, each tile read back and handed to
    /// `sink` as its batch completes (tiles in batch order; nothing of the frame is kept).
    Stream {
        /// The columns rendered (the whole width but for one region of a multi-device render).
        cols: Range<u32>,
        /// The rows rendered.
        rows: Range<u32>,
        /// Where the tiles go.
        sink: &'s mut dyn TileSink,
    },
}

impl Output<'_> {
    /// The first row rendered and the rows rendered.
    fn rows(&self, height: u32) -> (u32, u32) {
        match self {
            Output::Stream { rows, .. } => (rows.start, rows.end.saturating_sub(rows.start)),
            _ => (0, height),
        }
    }

    /// The first column rendered and the columns rendered.
    fn cols(&self, width: u32) -> (u32, u32) {
        match self {
            Output::Stream { cols, .. } => (cols.start, cols.end.saturating_sub(cols.start)),
            _ => (0, width),
        }
    }
}

struct Dispatcher<'a, 's> {
    device: &'a Arc<DeviceShared>,
    pool: &'a BufferPool,
    kernel: &'a Kernel,
    plan: &'a TilePlan,
    output: Output<'s>,
    /// The image pixel of the plan's pixel (0, 0) (streamed regions), and the image's size.
    x0: u32,
    y0: u32,
    image_size: [u32; 2],
    flags: u32,
    timeout: Duration,
    fault: Option<FaultInjection>,
    res: Resources,
    records: Vec<PixelRecord>,
    /// The frame of [`Output::Frame`] (empty otherwise).
    frame: Frame,
    /// The frame each tile of a stream is decoded into in turn (its memory reused).
    tile: Frame,
    /// The timestamps of a batch (reused).
    ticks: Vec<u64>,
    timestamps: Option<TimestampLog>,
    tiles_done: usize,
    fence_wait: Duration,
    readback: Duration,
    setup: Duration,
}

impl Dispatcher<'_, '_> {
    /// Where batch `b` is, for errors: its first tile at its place in the image (a streamed
    /// region's plan starts at the region's corner).
    fn site(&self, b: usize) -> super::error::TileSite {
        let mut site = self.plan.site(b);
        site.tile.x += self.x0;
        site.tile.y += self.y0;
        site
    }

    fn timeout_ns(&self) -> u64 {
        u64::try_from(self.timeout.as_nanos()).unwrap_or(u64::MAX)
    }

    /// Creates the resources of ring slot `s` for its first batch `b`.
    fn new_slot(&mut self, b: usize) -> Result<()> {
        let t0 = Instant::now();
        let d = &self.device.raw;
        let site = self.site(b);
        let timeout = self.timeout;
        let vk_err = |call, r| site.vk(call, r, timeout);
        let buffer = self.pool.take(
            self.device,
            self.plan.slot_bytes,
            // Kept by the context for later renders, where it may serve another slot.
            &format!("sdfmarch tile records, {} bytes", self.plan.slot_bytes),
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
        let site = self.site(b);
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
                    tile_origin: [rect.x + self.x0, rect.y + self.y0],
                    tile_size: [rect.w, rect.h],
                    image_size: self.image_size,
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
        }
        self.record_output(cmd, b);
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

    /// Records the end of batch `b` on `cmd`, after its dispatches: a barrier that makes the
    /// records visible to the host; or, into a caller's buffer, their copy there (one region
    /// per row of each tile) and a barrier that makes it visible to whatever comes next.
    fn record_output(&self, cmd: vk::CommandBuffer, b: usize) {
        let d = &self.device.raw;
        let barrier = |src, dst, src_stage, dst_stage| {
            let barrier = vk::MemoryBarrier::default()
                .src_access_mask(src)
                .dst_access_mask(dst);
            // SAFETY: recording only, on a command buffer in the recording state.
            unsafe {
                d.cmd_pipeline_barrier(
                    cmd,
                    src_stage,
                    dst_stage,
                    vk::DependencyFlags::empty(),
                    &[barrier],
                    &[],
                    &[],
                )
            };
        };
        let target = match &self.output {
            Output::Host | Output::Frame | Output::Stream { .. } => {
                // Shader writes → host reads (made available by the fence signal).
                barrier(
                    vk::AccessFlags::SHADER_WRITE,
                    vk::AccessFlags::HOST_READ,
                    vk::PipelineStageFlags::COMPUTE_SHADER,
                    vk::PipelineStageFlags::HOST,
                );
                return;
            }
            Output::Buffer(target) => *target,
        };
        barrier(
            vk::AccessFlags::SHADER_WRITE,
            vk::AccessFlags::TRANSFER_READ,
            vk::PipelineStageFlags::COMPUTE_SHADER,
            vk::PipelineStageFlags::TRANSFER,
        );
        let plan = self.plan;
        let rb = plan.record.bytes();
        let mut regions = Vec::new();
        for (k, i) in plan.batch_tiles(b).enumerate() {
            let rect = plan.tile_rect(i);
            for r in 0..u64::from(rect.h) {
                let pixel = (u64::from(rect.y) + r) * u64::from(plan.width) + u64::from(rect.x);
                regions.push(vk::BufferCopy {
                    src_offset: plan.tile_stride * k as u64 + r * u64::from(rect.w) * rb,
                    dst_offset: target.offset + pixel * rb,
                    size: u64::from(rect.w) * rb,
                });
            }
        }
        let slot = &self.res.slots[b % plan.slots as usize];
        // SAFETY: recording only; the source is the slot's buffer (transfer source usage),
        // the destination the caller's buffer, alive, of this device, with transfer
        // destination usage and `offset + size` bytes long (the contract of
        // `Context::target_buffer`); `render_to_buffer` checked that the image fits in `size`,
        // so every region lies in both buffers; tiles do not overlap, nor do their regions.
        unsafe { d.cmd_copy_buffer(cmd, slot.buffer.raw(), target.buffer, &regions) };
        // The copy → any later access on this queue (commands of later submissions included),
        // and the host.
        barrier(
            vk::AccessFlags::TRANSFER_WRITE,
            vk::AccessFlags::MEMORY_READ
                | vk::AccessFlags::MEMORY_WRITE
                | vk::AccessFlags::HOST_READ,
            vk::PipelineStageFlags::TRANSFER,
            vk::PipelineStageFlags::ALL_COMMANDS | vk::PipelineStageFlags::HOST,
        );
    }

    /// Reads the records of the batch of `tiles` back from slot `s` into the output on the
    /// host (nothing for a caller's buffer).
    fn read_back(&mut self, s: usize, tiles: Range<usize>) -> Result<()> {
        let plan = self.plan;
        let slot = &self.res.slots[s];
        if matches!(self.output, Output::Buffer(_)) {
            return Ok(());
        }
        slot.buffer.invalidate()?;
        let bytes = slot
            .buffer
            .mapped()
            .expect("read-back buffers are mapped (checked at creation)");
        let at = |k: usize| (plan.tile_stride * k as u64) as usize;
        match &mut self.output {
            Output::Frame => {
                let batch: Vec<(usize, TileRect)> = tiles
                    .enumerate()
                    .map(|(k, i)| (at(k), plan.tile_rect(i)))
                    .collect();
                decode_tiles(&mut self.frame, bytes, &batch, plan.record);
            }
            Output::Stream { sink, .. } => {
                for (k, i) in tiles.enumerate() {
                    let rect = plan.tile_rect(i);
                    records::reshape(&mut self.tile, rect.w, rect.h, plan.record);
                    let origin = TileRect { x: 0, y: 0, ..rect };
                    decode_tiles(&mut self.tile, bytes, &[(at(k), origin)], plan.record);
                    sink.tile(rect.x + self.x0, rect.y + self.y0, &self.tile)?;
                }
            }
            Output::Host => {
                for (k, i) in tiles.enumerate() {
                    copy_tile(
                        &bytes[at(k)..],
                        plan.tile_rect(i),
                        plan.width,
                        &mut self.records,
                    );
                }
            }
            Output::Buffer(_) => {}
        }
        Ok(())
    }

    /// Waits for batch `b`, copies its records into the frame and reads its timestamps.
    fn harvest(&mut self, b: usize, progress: &mut dyn FnMut(usize, usize)) -> Result<()> {
        let plan = self.plan;
        let site = self.site(b);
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
        let tiles = plan.batch_tiles(b);
        self.read_back(s, tiles.clone())?;
        if let (Some(pool), Some(log)) = (&self.res.query_pool, &mut self.timestamps) {
            let ticks = &mut self.ticks;
            ticks.clear();
            ticks.resize(tiles.len() * 2, 0);
            let base = s as u32 * plan.tiles_per_batch * 2;
            timing::read_timestamps(self.device, pool.raw(), base, ticks)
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

/// Renders `kernel` over a `width`×`height` image, tile by tile, into `output`, its read-back
/// buffers from `pool` (and back into it when the render ends well). Returns the records of
/// [`Output::Host`] ([`GpuRender::records`], empty otherwise) and the frame of
/// [`Output::Frame`] (0×0 otherwise).
#[allow(clippy::too_many_arguments)] // crate-internal; Context::render is the public entry point
pub(crate) fn render(
    device: &Arc<DeviceShared>,
    pool: &BufferPool,
    kernel: &Kernel,
    (width, height): (u32, u32),
    config: &DispatchConfig,
    output: Output<'_>,
    (timeout, fault): (Duration, Option<FaultInjection>),
    progress: &mut dyn FnMut(usize, usize),
) -> Result<(GpuRender, Frame)> {
    let start = Instant::now();
    if !Arc::ptr_eq(&kernel.device, device) {
        return Err(GpuError::ForeignKernel);
    }
    let record = kernel.record_layout();
    match &output {
        Output::Buffer(target) => check_target(device, target, (width, height), record)?,
        Output::Host if record != RecordLayout::Full => {
            return Err(GpuError::InvalidDispatch(
                "the kernel writes colour records (abi::ColourRecord): render it into a frame \
                 (Context::render_frame, render_stream), not into PixelRecords"
                    .into(),
            ));
        }
        _ => {}
    }
    let ([x0, y0], [cols, rows]) = region(&output, width, height)?;
    let plan = plan_tiles_for(
        cols,
        rows,
        kernel.workgroup(),
        record,
        config,
        &PlanLimits::of(&device.info),
    )?;
    let res = create_resources(device, kernel, &plan)?;
    let timestamps = device.info.timestamps.then(|| {
        TimestampLog::new(
            plan.tiles,
            device.info.timestamp_valid_bits,
            device.info.timestamp_period_ns,
        )
    });
    let (records, frame) = match output {
        Output::Host => (
            vec![PixelRecord::default(); width as usize * height as usize],
            Frame::new(0, 0),
        ),
        Output::Frame => (Vec::new(), records::frame_for(width, height, record)),
        Output::Buffer(_) | Output::Stream { .. } => (Vec::new(), Frame::new(0, 0)),
    };
    let mut disp = Dispatcher {
        device,
        pool,
        kernel,
        plan: &plan,
        output,
        x0,
        y0,
        image_size: [width, height],
        flags: config.flags,
        timeout,
        fault,
        res,
        records,
        frame,
        tile: Frame::new(0, 0),
        ticks: Vec::new(),
        timestamps,
        tiles_done: 0,
        fence_wait: Duration::ZERO,
        readback: Duration::ZERO,
        setup: start.elapsed(),
    };
    disp.run(progress)?;
    let timing = disp.timing();
    let records = std::mem::take(&mut disp.records);
    let frame = std::mem::replace(&mut disp.frame, Frame::new(0, 0));
    // Every batch was harvested: the buffers are free for the next render.
    pool.give_back(
        std::mem::take(&mut disp.res.slots)
            .into_iter()
            .map(|s| s.buffer),
    );
    drop(disp);
    let mut out = GpuRender {
        width,
        height,
        records,
        plan,
        timing,
    };
    out.timing.wall = start.elapsed();
    Ok((out, frame))
}

impl Dispatcher<'_, '_> {
    /// Submits every batch, a ring of `slots` in flight, and harvests them all.
    fn run(&mut self, progress: &mut dyn FnMut(usize, usize)) -> Result<()> {
        let plan = self.plan;
        let slots = plan.slots as usize;
        for b in 0..plan.batches {
            let s = b % slots;
            if s == self.res.slots.len() {
                self.new_slot(b)?;
            } else if let Some(prev) = self.res.slots[s].pending {
                self.harvest(prev, progress)?;
            }
            self.submit(b)?;
        }
        for b in plan.batches.saturating_sub(slots)..plan.batches {
            self.harvest(b, progress)?;
        }
        Ok(())
    }

    /// The times of the finished render (its wall time still to be set).
    fn timing(&mut self) -> Timing {
        let (tile_ns, gpu_sum_ns, gpu_span_ns) = match self.timestamps.take() {
            Some(log) => {
                let (t, sum, span) = log.finish();
                (Some(t), Some(sum), Some(span))
            }
            None => (None, None, None),
        };
        Timing {
            tile_ns,
            gpu_sum_ns,
            gpu_span_ns,
            wall: Duration::ZERO,
            setup: self.setup,
            fence_wait: self.fence_wait,
            readback: self.readback,
            tiles: self.plan.tiles,
            batches: self.plan.batches,
        }
    }
}

/// The pools of a render (command, descriptor and, with timestamps, query pool); slots come
/// with their first batches.
fn create_resources(
    device: &Arc<DeviceShared>,
    kernel: &Kernel,
    plan: &TilePlan,
) -> Result<Resources> {
    let (command_pool, descriptor_pool) = create_pools(device, kernel, plan)?;
    let query_pool = if device.info.timestamps {
        Some(timing::create_query_pool(
            device,
            plan.slots * plan.tiles_per_batch * 2,
        )?)
    } else {
        None
    };
    Ok(Resources {
        slots: Vec::with_capacity(plan.slots as usize),
        query_pool,
        descriptor_pool,
        command_pool,
        device: device.clone(),
    })
}

/// The first pixel and the size of the part of a `width`×`height` image `output` wants (the
/// whole image but for a stream), refused when it does not lie in the image.
fn region(output: &Output<'_>, width: u32, height: u32) -> Result<([u32; 2], [u32; 2])> {
    let (y0, rows) = output.rows(height);
    let (x0, cols) = output.cols(width);
    for (start, n, of, what) in [(y0, rows, height, "rows"), (x0, cols, width, "columns")] {
        if u64::from(start) + u64::from(n) > u64::from(of) {
            return Err(GpuError::InvalidDispatch(format!(
                "{what} {start}..{} of a {width}x{height} image",
                u64::from(start) + u64::from(n)
            )));
        }
    }
    Ok(([x0, y0], [cols, rows]))
}

/// Refuses a caller's buffer of another device, or too small for the image.
fn check_target(
    device: &DeviceShared,
    target: &TargetBuffer,
    (width, height): (u32, u32),
    record: RecordLayout,
) -> Result<()> {
    if target.device != device.raw.handle() {
        return Err(GpuError::InvalidDispatch(
            "the target buffer belongs to another device than the context's".into(),
        ));
    }
    let rb = record.bytes();
    let needed = u64::from(width) * u64::from(height) * rb;
    if needed > target.size {
        return Err(GpuError::InvalidDispatch(format!(
            "a {width}x{height} image needs {needed} bytes of records ({rb} per \
             pixel) but the target buffer has {} bytes from offset {}",
            target.size, target.offset
        )));
    }
    Ok(())
}

/// The command pool of a render and its descriptor pool (one set per slot of the plan).
fn create_pools(
    device: &Arc<DeviceShared>,
    kernel: &Kernel,
    plan: &TilePlan,
) -> Result<(Owned<vk::CommandPool>, Owned<vk::DescriptorPool>)> {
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
    Ok((command_pool, descriptor_pool))
}
