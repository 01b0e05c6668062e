//! A CPU render that also returns per-pixel diagnostics (overshooting steps, normal fallbacks)
//! for the stability report. The frame is the one [`super::render`] makes: the diagnostics only
//! observe the march and the normal estimate, they change nothing.

use rayon::prelude::*;

use super::shade::{PixelDiagnostics, Shader};
use crate::frame::Frame;
use crate::precision::Precision;
use crate::precision::real::Real;
use crate::scene::Scene;

/// Per-pixel diagnostics of a render, row-major like the frame.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Diagnostics {
    /// Overshooting steps of each pixel's primary ray ([`super::MarchEnd::overshoots`]).
    pub overshoots: Vec<u32>,
    /// Pixels whose normal estimate fell back to the reversed ray direction.
    pub normal_fallback: Vec<bool>,
}

impl Diagnostics {
    /// Diagnostics of `n` pixels, all zero.
    pub fn new(n: usize) -> Diagnostics {
        Diagnostics {
            overshoots: vec![0; n],
            normal_fallback: vec![false; n],
        }
    }
    /// Pixels whose ray overshot at least once.
    pub fn overshooting_pixels(&self) -> usize {
        self.overshoots.iter().filter(|&&o| o > 0).count()
    }
    /// All overshooting steps.
    pub fn overshoot_steps(&self) -> u64 {
        self.overshoots.iter().map(|&o| u64::from(o)).sum()
    }
    /// Pixels whose normal fell back.
    pub fn fallback_pixels(&self) -> usize {
        self.normal_fallback.iter().filter(|&&f| f).count()
    }
    /// Stores one pixel's diagnostics.
    pub fn set(&mut self, i: usize, d: PixelDiagnostics) {
        self.overshoots[i] = d.overshoots;
        self.normal_fallback[i] = d.normal_fallback;
    }
}

/// Renders a scene on the CPU as [`super::render`] does and returns the diagnostics too.
pub fn render_with_diagnostics(
    scene: &Scene,
    width: u32,
    height: u32,
    precision: Precision,
) -> (Frame, Diagnostics) {
    match precision {
        Precision::F32 => render_in::<f32>(scene, width, height),
        Precision::F64 => render_in::<f64>(scene, width, height),
    }
}

fn render_in<T: Real>(scene: &Scene, width: u32, height: u32) -> (Frame, Diagnostics) {
    let analysis = scene.analyse();
    let shader = Shader::<T>::new(scene, &analysis, width, height);
    let rows: Vec<Vec<_>> = (0..height)
        .into_par_iter()
        .map(|y| (0..width).map(|x| shader.pixel_diagnostic(x, y)).collect())
        .collect();
    let mut frame = Frame::new(width, height);
    let mut diag = Diagnostics::new(frame.len());
    for (i, (r, d)) in rows.into_iter().flatten().enumerate() {
        super::put(&mut frame, i, &r);
        diag.set(i, d);
    }
    (frame, diag)
}
