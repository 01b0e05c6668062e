//! The CPU reference through the render layer: timed like a Vulkan render.

use std::time::{Duration, Instant};

use super::Rendered;
use crate::Precision;
use crate::cpu;
use crate::scene::Scene;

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

/// Renders rows `rows` of a scene with the CPU reference in bands of at most `band_rows` rows,
/// each handed to `sink` in order ([`crate::cpu::render_bands`]); returns the time it took.
#[allow(clippy::too_many_arguments)] // the render's inputs, its rows and where they go
pub fn render_cpu_bands<E>(
    scene: &Scene,
    size: (u32, u32),
    precision: Precision,
    rows: std::ops::Range<u32>,
    band_rows: u32,
    sink: &mut dyn FnMut(u32, &crate::frame::Frame) -> Result<(), E>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Duration, E> {
    let start = Instant::now();
    cpu::render_bands(scene, size, precision, rows, band_rows, sink, progress)?;
    Ok(start.elapsed())
}
