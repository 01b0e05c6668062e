//! The CPU reference through the render layer: timed like a Vulkan render.

use std::time::{Duration, Instant};

use super::Rendered;
use crate::Precision;
use crate::codegen::Variant;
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
    render_cpu_with(
        scene,
        width,
        height,
        precision,
        Variant::Specialised,
        progress,
    )
}

/// [`render_cpu`] with primary rays traced as `variant`'s kernel traces them
/// ([`Variant::algorithm`]; the shading variants draw the same picture on the CPU).
pub fn render_cpu_with(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    variant: Variant,
    progress: &(dyn Fn(u32) + Sync),
) -> Rendered {
    let start = Instant::now();
    let frame = cpu::render_with(
        scene,
        width,
        height,
        precision,
        variant.algorithm(),
        progress,
    );
    Rendered {
        frame,
        compile: Duration::ZERO,
        pipeline: Duration::ZERO,
        warmup: Duration::ZERO,
        timing: None,
        wall: start.elapsed(),
        kernel_source: None,
    }
}
