//! Timestamp queries: two per tile (before and after its dispatch), converted to nanoseconds
//! with `timestampPeriod` and masked to `timestampValidBits`.

use std::sync::Arc;
use std::time::Duration;

use ash::vk;
use serde::Serialize;

use super::device::DeviceShared;
use super::error::{Result, VkContext};
use super::object::Owned;

/// Times of one render.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Timing {
    /// GPU time of each tile (end − start timestamp) in tile order, `None` when the device has
    /// no timestamps. Dispatches of a batch may overlap on the GPU, so a tile's time can include
    /// part of its neighbours'.
    pub tile_ns: Option<Vec<f64>>,
    /// Sum of the tile times.
    pub gpu_sum_ns: Option<f64>,
    /// From the first tile's start timestamp to the last end timestamp of the frame.
    pub gpu_span_ns: Option<f64>,
    /// Host wall time of the whole render (setup, submissions, waits, read-back).
    pub wall: Duration,
    /// Host time creating pools, buffers, descriptor sets, fences and the query pool.
    pub setup: Duration,
    /// Host time blocked in fence waits.
    pub fence_wait: Duration,
    /// Host time copying records (and timestamps) into the frame. It overlaps the GPU work of
    /// the other batches in flight; on a CPU device (lavapipe) the two compete for the cores.
    pub readback: Duration,
    /// Tiles dispatched.
    pub tiles: usize,
    /// Command buffers submitted.
    pub batches: usize,
}

/// The mask of the meaningful bits of a timestamp.
pub fn timestamp_mask(valid_bits: u32) -> u64 {
    if valid_bits >= 64 {
        u64::MAX
    } else {
        (1u64 << valid_bits) - 1
    }
}

/// Ticks from `start` to `end`, both masked to `valid_bits` (one wrap-around is handled).
pub fn tick_delta(start: u64, end: u64, valid_bits: u32) -> u64 {
    let mask = timestamp_mask(valid_bits);
    (end & mask).wrapping_sub(start & mask) & mask
}

/// Collects the timestamps of a frame, tile by tile.
#[derive(Debug)]
pub(crate) struct TimestampLog {
    valid_bits: u32,
    period_ns: f64,
    first_start: Option<u64>,
    max_end: u64,
    tile_ns: Vec<f64>,
}

impl TimestampLog {
    /// A log for `tiles` tiles.
    pub fn new(tiles: usize, valid_bits: u32, period_ns: f32) -> TimestampLog {
        TimestampLog {
            valid_bits,
            period_ns: f64::from(period_ns),
            first_start: None,
            max_end: 0,
            tile_ns: vec![0.0; tiles],
        }
    }

    /// Records the (start, end) ticks of a tile. Tiles must come in submission order (the first
    /// call is the frame's first tile).
    pub fn record(&mut self, tile: usize, start: u64, end: u64) {
        let first = *self.first_start.get_or_insert(start);
        self.tile_ns[tile] = tick_delta(start, end, self.valid_bits) as f64 * self.period_ns;
        self.max_end = self.max_end.max(tick_delta(first, end, self.valid_bits));
    }

    /// (tile times, sum, span).
    pub fn finish(self) -> (Vec<f64>, f64, f64) {
        let sum = self.tile_ns.iter().sum();
        let span = self.max_end as f64 * self.period_ns;
        (self.tile_ns, sum, span)
    }
}

/// Creates a timestamp query pool of `count` queries.
pub(crate) fn create_query_pool(
    device: &Arc<DeviceShared>,
    count: u32,
) -> Result<Owned<vk::QueryPool>> {
    let info = vk::QueryPoolCreateInfo::default()
        .query_type(vk::QueryType::TIMESTAMP)
        .query_count(count);
    // SAFETY: valid create info on a live device.
    let raw = unsafe { device.raw.create_query_pool(&info, None) }.vk("vkCreateQueryPool")?;
    Ok(Owned::new(device, raw))
}

/// Reads `count` 64-bit timestamps starting at `first` (after the fence of the batch that
/// wrote them was waited for).
pub(crate) fn read_timestamps(
    device: &DeviceShared,
    pool: vk::QueryPool,
    first: u32,
    out: &mut [u64],
) -> std::result::Result<(), vk::Result> {
    // SAFETY: the queries were reset and written by a batch whose fence has signalled, so the
    // results are available; `out` has one u64 per query (TYPE_64, tightly packed).
    unsafe {
        device.raw.get_query_pool_results(
            pool,
            first,
            out,
            vk::QueryResultFlags::TYPE_64 | vk::QueryResultFlags::WAIT,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deltas_mask_and_wrap() {
        assert_eq!(tick_delta(10, 25, 64), 15);
        assert_eq!(tick_delta(0xf_ffff_fff0, 0x10, 36), 0x20);
        assert_eq!(tick_delta(0xff00_0000_0000_0005, 0x7, 36), 2);
        let mut log = TimestampLog::new(2, 64, 2.0);
        log.record(0, 100, 110);
        log.record(1, 105, 130);
        let (t, sum, span) = log.finish();
        assert_eq!(t, vec![20.0, 50.0]);
        assert_eq!(sum, 70.0);
        assert_eq!(span, 60.0);
    }
}
