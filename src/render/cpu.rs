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
