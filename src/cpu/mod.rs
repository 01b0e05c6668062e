//! The CPU reference: sphere tracing and shading of a scene in f32 or f64, parallel over rows
//! with rayon. This code is the specification the GPU kernel is checked against.

pub mod analytic;
pub mod diagnostic;
pub mod program;
pub mod repeat;
pub mod sample;
pub mod sdf;
pub mod shade;
pub mod shadow;
pub mod slab;
pub mod spheres;
pub mod trig;

use rayon::prelude::*;

use crate::frame::Frame;
use crate::plan::march::Algorithm;
use crate::precision::Precision;
use crate::precision::real::Real;
use crate::scene::Scene;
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
        put(&mut frame, i, &r);
    }
    frame
}

/// Pixel `i` of `frame` from its result (alpha 1 on a hit, 0 elsewhere).
pub(crate) fn put(frame: &mut Frame, i: usize, r: &PixelResult) {
    let alpha = if r.outcome == crate::frame::Outcome::Hit {
        1.0
    } else {
        0.0
    };
    frame.color[i] = [r.rgb[0], r.rgb[1], r.rgb[2], alpha];
    frame.depth[i] = r.t;
    frame.normal[i] = r.normal;
    frame.steps[i] = r.steps;
    frame.material[i] = r.material;
    frame.outcome[i] = r.outcome;
}

/// Renders rows `rows` of a `width`×`height` image on the CPU in bands of at most `band_rows`
/// rows, handing each band to `sink` in order (rows in parallel within a band): host memory
/// holds one band, never the frame. The pixels are [`render_with`]'s for the precision and
/// primary-ray algorithm given. `progress` is called with the
/// rows finished so far. The first error of `sink` ends the render and is returned.
#[allow(clippy::too_many_arguments)] // the render's inputs, its rows and where they go
pub fn render_bands<E>(
    scene: &Scene,
    (width, height): (u32, u32),
    (precision, algorithm): (Precision, Algorithm),
    rows: std::ops::Range<u32>,
    band_rows: u32,
    sink: &mut dyn FnMut(u32, &Frame) -> Result<(), E>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(), E> {
    let size = (width, height);
    match precision {
        Precision::F32 => {
            bands_in::<f32, E>(scene, size, algorithm, rows, band_rows, sink, progress)
        }
        Precision::F64 => {
            bands_in::<f64, E>(scene, size, algorithm, rows, band_rows, sink, progress)
        }
    }
}

#[allow(clippy::too_many_arguments)] // render_bands's, its precision resolved
fn bands_in<T: Real, E>(
    scene: &Scene,
    (width, height): (u32, u32),
    algorithm: Algorithm,
    rows: std::ops::Range<u32>,
    band_rows: u32,
    sink: &mut dyn FnMut(u32, &Frame) -> Result<(), E>,
    progress: &(dyn Fn(u32) + Sync),
) -> Result<(), E> {
    let analysis = scene.analyse();
    let shader = Shader::<T>::with_algorithm(scene, &analysis, width, height, algorithm);
    let done = std::sync::atomic::AtomicU32::new(0);
    let mut y = rows.start;
    while y < rows.end {
        let n = band_rows.max(1).min(rows.end - y);
        let pixels: Vec<Vec<PixelResult>> = (y..y + n)
            .into_par_iter()
            .map(|row| {
                let r = (0..width).map(|x| shader.pixel(x, row)).collect();
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1);
                r
            })
            .collect();
        let mut band = Frame::new(width, n);
        for (i, r) in pixels.into_iter().flatten().enumerate() {
            put(&mut band, i, &r);
        }
        sink(y, &band)?;
        y += n;
    }
    Ok(())
}
