//! What a render needs of the host: memory for the frame, checked before any work.

use super::{RenderError, Result};

/// Host bytes a render needs per pixel at its peak: the frame (16 B colour, 4 depth, 12 normal,
/// 4 steps, 4 material, 1 outcome: 41 B) and the read-back records it is built from (48 B,
/// [`crate::abi::PIXEL_RECORD_BYTES`]), rounded up.
pub const HOST_BYTES_PER_PIXEL: u64 = 96;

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
