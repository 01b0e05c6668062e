//! The rendered frame: linear f32 RGBA plus per-pixel AOVs (hit distance, surface normal, step
//! count, material id, how the ray ended). Every backend produces one; diffs and writers consume it.
//!
//! Beside it: [`output`] (PNG/EXR images, AOV heat maps, atomic file writes), [`stream`]
//! (tiles in any order to rows in order), [`encode`] (the streaming PNG and EXR encoders),
//! [`part`] (a shard's partial frame file), [`codec`] (the binary frame format), [`diff`]
//! (frame comparison) and the tone map ([`tone_map_u8`], by table [`ToneMapU8`]).

#[doc(hidden)]
pub mod codec;
pub mod diff;
pub mod encode;
pub mod output;
pub mod part;
pub mod stream;
mod target;
mod tone;

pub use tone::{ToneMapU8, tone_map, tone_map_u8};

use serde::{Deserialize, Serialize};

/// Material id of pixels whose ray hit nothing.
pub const NO_MATERIAL: u32 = u32::MAX;

/// How a primary ray ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Outcome {
    /// The ray reached a surface (distance below the hit epsilon).
    Hit = 0,
    /// The ray passed the far plane.
    Far = 1,
    /// The ray ran out of steps.
    MaxSteps = 2,
    /// Not computed: the driver ended the kernel's loops before this pixel was done (a loop
    /// limiter, such as llvmpipe's 65535 iterations per SIMD vector; see
    /// [`crate::gpu::Context::loop_limit`]). The kernel detects it (`shaders/lib/pixel.glsl`) and
    /// writes this instead of a picture it cannot vouch for; the CPU reference never does.
    LoopLimit = 3,
}

impl Outcome {
    /// Every outcome, in code order.
    pub const ALL: [Outcome; 4] = [
        Outcome::Hit,
        Outcome::Far,
        Outcome::MaxSteps,
        Outcome::LoopLimit,
    ];

    /// From the integer code used by the GPU kernel and the frame files (0 hit, 1 far, 2 out of
    /// steps, 3 loop limit); `None` for any other code.
    pub fn from_code(c: u32) -> Option<Outcome> {
        Outcome::ALL.get(c as usize).copied()
    }
}

/// A rendered image with its AOVs, row-major from the top-left pixel. A frame of a render whose
/// outputs need only colour ([`Frame::colour_only`]: a PNG, its statistics) holds no surface
/// channels: `depth`, `normal` and `material` are empty ([`Frame::has_surface`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Linear RGBA (alpha 1 where a ray hit, 0 elsewhere).
    pub color: Vec<[f32; 4]>,
    /// Distance along the ray where marching ended.
    pub depth: Vec<f32>,
    /// World-space unit surface normal of the shaded hit (the normal shading used, the
    /// fallback toward the eye included); `[0, 0, 0]` where the ray missed or was not computed.
    pub normal: Vec<[f32; 3]>,
    /// Marching steps per pixel.
    pub steps: Vec<u32>,
    /// Material id per pixel ([`NO_MATERIAL`] for misses).
    pub material: Vec<u32>,
    /// How each ray ended.
    pub outcome: Vec<Outcome>,
}

impl Frame {
    /// A frame of a size, every pixel black and missed.
    pub fn new(width: u32, height: u32) -> Frame {
        Frame::blank(width, height, true)
    }

    /// A frame of a size with colour, steps and outcome only (every pixel black and missed),
    /// and no surface channels: what a kernel writing [`crate::abi::ColourRecord`]s fills.
    pub fn colour_only(width: u32, height: u32) -> Frame {
        Frame::blank(width, height, false)
    }

    /// Every pixel black and missed; the surface channels only with `surface`.
    fn blank(width: u32, height: u32, surface: bool) -> Frame {
        let n = width as usize * height as usize;
        let m = if surface { n } else { 0 };
        Frame {
            width,
            height,
            color: vec![[0.0; 4]; n],
            depth: vec![0.0; m],
            normal: vec![[0.0; 3]; m],
            steps: vec![0; n],
            material: vec![NO_MATERIAL; m],
            outcome: vec![Outcome::Far; n],
        }
    }

    /// True when pixel `i` of both frames has the same colour bits, steps and outcome: all that
    /// every record holds (a colour-only frame's pixel against a full one's).
    pub fn same_pixel(&self, other: &Frame, i: usize) -> bool {
        self.color[i].map(f32::to_bits) == other.color[i].map(f32::to_bits)
            && self.steps[i] == other.steps[i]
            && self.outcome[i] == other.outcome[i]
    }

    /// A new frame of a size with the channels this one has ([`Frame::new`] or
    /// [`Frame::colour_only`]).
    pub fn blank_like(&self, width: u32, height: u32) -> Frame {
        Frame::blank(width, height, self.has_surface())
    }

    /// True when the frame has its surface channels (depth, normal, material) for every pixel;
    /// false for a [`Frame::colour_only`] frame of at least one pixel.
    pub fn has_surface(&self) -> bool {
        let n = self.len();
        self.depth.len() == n && self.normal.len() == n && self.material.len() == n
    }

    /// Drops the surface channels (a frame as small as colour-only outputs need).
    pub fn drop_surface(&mut self) {
        self.depth = Vec::new();
        self.normal = Vec::new();
        self.material = Vec::new();
    }

    /// Copies the pixels `from` of `src` to this frame's pixels from index `at` on: colour,
    /// steps and outcome, and the surface channels where both frames have them.
    ///
    /// # Panics
    ///
    /// When a range lies outside its frame.
    pub fn copy_pixels(&mut self, at: usize, src: &Frame, from: std::ops::Range<usize>) {
        let to = at..at + from.len();
        self.color[to.clone()].copy_from_slice(&src.color[from.clone()]);
        self.steps[to.clone()].copy_from_slice(&src.steps[from.clone()]);
        self.outcome[to.clone()].copy_from_slice(&src.outcome[from.clone()]);
        if self.has_surface() && src.has_surface() {
            self.depth[to.clone()].copy_from_slice(&src.depth[from.clone()]);
            self.normal[to.clone()].copy_from_slice(&src.normal[from.clone()]);
            self.material[to].copy_from_slice(&src.material[from]);
        }
    }

    /// Number of pixels.
    pub fn len(&self) -> usize {
        self.color.len()
    }

    /// True for a 0-pixel frame.
    pub fn is_empty(&self) -> bool {
        self.color.is_empty()
    }

    /// Index of pixel (x, y).
    pub fn index(&self, x: u32, y: u32) -> usize {
        y as usize * self.width as usize + x as usize
    }

    /// True when the ray of pixel i hit a surface.
    pub fn is_hit(&self, i: usize) -> bool {
        self.outcome[i] == Outcome::Hit
    }

    /// Counts of (hit, far, out-of-steps, loop-limit) pixels, indexed by [`Outcome`] code.
    pub fn outcome_counts(&self) -> [usize; 4] {
        let mut c = [0; 4];
        for o in &self.outcome {
            c[*o as usize] += 1;
        }
        c
    }

    /// Pixels the device did not compute ([`Outcome::LoopLimit`]).
    pub fn loop_limited(&self) -> usize {
        self.outcome_counts()[Outcome::LoopLimit as usize]
    }

    /// Number of colour channels that are NaN or infinite.
    pub fn non_finite_count(&self) -> usize {
        self.color
            .iter()
            .flat_map(|c| c.iter())
            .filter(|v| !v.is_finite())
            .count()
    }

    /// Mean step count.
    pub fn mean_steps(&self) -> f64 {
        if self.is_empty() {
            return 0.0;
        }
        self.steps.iter().map(|&s| f64::from(s)).sum::<f64>() / self.len() as f64
    }
}
