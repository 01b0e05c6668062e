//! The tile plan of a render: a pure function of the image, the configuration and the device
//! limits ([`plan_tiles`]): the tiles, their batches, the ring of batches in flight and the
//! device memory they need.

use std::ops::Range;

use serde::Serialize;

use super::device::DeviceInfo;
use super::error::{GpuError, Result, TileSite};
use super::rect::TileRect;
use crate::abi::RecordLayout;

/// How to split a render into tiles and batches.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub struct DispatchConfig {
    /// Nominal tile size in pixels; clamped to the image (a tile larger than the image is the
    /// whole image). The workgroup size is the kernel's ([`crate::gpu::Kernel::workgroup`]).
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
    /// The record the kernel writes per pixel.
    pub record: RecordLayout,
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

/// Plans a render of a kernel that writes the whole [`crate::abi::PixelRecord`] (the largest
/// record: its buffers and checks bound those of any kernel): [`plan_tiles_for`].
pub fn plan_tiles(
    width: u32,
    height: u32,
    workgroup: [u32; 2],
    config: &DispatchConfig,
    limits: &PlanLimits,
) -> Result<TilePlan> {
    plan_tiles_for(width, height, workgroup, RecordLayout::Full, config, limits)
}

/// Plans a render of a kernel writing `record`s: validates the sizes (before any work) and
/// splits the image into tiles.
pub fn plan_tiles_for(
    width: u32,
    height: u32,
    workgroup: [u32; 2],
    record: RecordLayout,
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
    let rb = record.bytes();
    let tile_bytes = u64::from(tile[0]) * u64::from(tile[1]) * rb;
    if tile_bytes > u64::from(limits.max_storage_buffer_range) {
        return Err(GpuError::InvalidTile {
            tile: config.tile,
            reason: format!(
                "{}×{} records of {rb} bytes = {tile_bytes} bytes exceed \
                 maxStorageBufferRange = {}; the largest square tile that fits is {fit}×{fit}",
                tile[0],
                tile[1],
                limits.max_storage_buffer_range,
                fit = ((f64::from(limits.max_storage_buffer_range) / rb as f64)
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
        record,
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

    pub(super) fn site(&self, batch: usize) -> TileSite {
        let r = self.batch_tiles(batch);
        TileSite {
            tile: self.tile_rect(r.start),
            batch,
            tiles_in_batch: r.len() as u32,
        }
    }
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
