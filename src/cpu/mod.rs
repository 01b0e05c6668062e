//! The CPU reference: sphere tracing and shading of a scene in f32 or f64, parallel over rows
//! with rayon. This code is the specification the GPU kernel is checked against.

pub mod analytic;
pub mod diagnostic;
pub mod program;
pub mod real;
pub mod repeat;
pub mod sdf;
pub mod shade;
pub mod trig;
pub mod vec3;

use rayon::prelude::*;

use crate::Precision;
use crate::frame::Frame;
use crate::plan::march::Algorithm;
use crate::scene::Scene;
use real::Real;
pub use shade::{MarchEnd, PixelDiagnostics, PixelResult, Shader};

/// Renders a scene on the CPU. `progress` is called with the number of rows finished so far
/// (from worker threads, so it must be cheap and thread-safe).
pub fn render(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    progress: &(dyn Fn(u32) + Sync),
) -> Frame {
    render_with(
        scene,
        width,
        height,
        precision,
        Algorithm::SceneAware,
        progress,
    )
}

/// [`render`] with primary rays traced by `algorithm` ([`crate::plan::march`]).
pub fn render_with(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
    algorithm: Algorithm,
    progress: &(dyn Fn(u32) + Sync),
) -> Frame {
    match precision {
        Precision::F32 => render_in::<f32>(scene, width, height, algorithm, progress),
        Precision::F64 => render_in::<f64>(scene, width, height, algorithm, progress),
    }
}

fn render_in<T: Real>(
    scene: &Scene,
    width: u32,
    height: u32,
    algorithm: Algorithm,
    progress: &(dyn Fn(u32) + Sync),
) -> Frame {
    let analysis = scene.analyse();
    let shader = Shader::<T>::with_algorithm(scene, &analysis, width, height, algorithm);
    let mut frame = Frame::new(width, height);
    let done = std::sync::atomic::AtomicU32::new(0);
    let rows: Vec<Vec<PixelResult>> = (0..height)
        .into_par_iter()
        .map(|y| {
            let row = (0..width).map(|x| shader.pixel(x, y)).collect();
            progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
            row
        })
        .collect();
    for (i, r) in rows.into_iter().flatten().enumerate() {
        let alpha = if r.outcome == crate::frame::Outcome::Hit {
            1.0
        } else {
            0.0
        };
        frame.color[i] = [r.rgb[0], r.rgb[1], r.rgb[2], alpha];
        frame.depth[i] = r.t;
        frame.steps[i] = r.steps;
        frame.material[i] = r.material;
        frame.outcome[i] = r.outcome;
    }
    frame
}
