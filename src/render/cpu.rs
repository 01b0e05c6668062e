//! The CPU reference through the render layer: timed like a Vulkan render. Every entry point
//! checks the scene first ([`Scene::validate_for`] its precision), as the Vulkan renderer does
//! before it compiles: a scene made with the builder that no file could hold (an empty union, a
//! NaN, no light) is an error naming its node, never a panic or a picture of nonsense.

use std::time::{Duration, Instant};

use super::{Rendered, Result};
use crate::codegen::Variant;
use crate::cpu;
use crate::precision::Precision;
use crate::scene::Scene;

/// Renders a scene with the CPU reference, timed; a scene that is not valid, or holds values
/// `precision` cannot, is refused by node path ([`super::RenderError::Scene`]).
pub fn render_cpu(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Rendered> {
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
) -> Result<Rendered> {
    scene.validate_for(&[precision])?;
    let start = Instant::now();
    let frame = cpu::render_with(
        scene,
        width,
        height,
        precision,
        variant.algorithm(),
        progress,
    );
    Ok(Rendered {
        frame,
        compile: Duration::ZERO,
        pipeline: Duration::ZERO,
        warmup: Duration::ZERO,
        timing: None,
        wall: start.elapsed(),
        kernel_source: None,
    })
}

/// Renders rows `rows` of a scene with the CPU reference in bands of at most `band_rows` rows,
/// each handed to `sink` in order ([`crate::cpu::render_bands`]), primary rays traced as
/// `variant`'s kernel traces them (as [`render_cpu_with`]); returns the time it took. A scene
/// [`render_cpu`] refuses is refused here too, before any band.
#[allow(clippy::too_many_arguments)] // the render's inputs, its rows and where they go
pub fn render_cpu_bands<E: From<crate::scene::SceneError>>(
    scene: &Scene,
    size: (u32, u32),
    (precision, variant): (Precision, Variant),
    rows: std::ops::Range<u32>,
    band_rows: u32,
    sink: &mut dyn FnMut(u32, &crate::frame::Frame) -> Result<(), E>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<Duration, E> {
    scene.validate_for(&[precision])?;
    let start = Instant::now();
    let how = (precision, variant.algorithm());
    cpu::render_bands(scene, size, how, rows, band_rows, sink, progress)?;
    Ok(start.elapsed())
}
