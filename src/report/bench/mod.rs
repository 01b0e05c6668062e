//! The `bench` report: rays per second of the Vulkan backend (specialised, all-features and
//! naive kernels), the CPU reference and a hand-written kernel, measured in one run on one
//! machine, for the seed scene and for scenes of growing primitive count at equal screen coverage
//! ([`scaled_scene`]); compile times and the render after a cold start with warm caches.
//!
//! Each case renders every runner once untimed (compilation, pipeline creation, first touch of
//! memory), then times `repeats` renders round-robin over the runners, so a drift of the machine
//! spreads over all of them; a runner's time is the median host wall time of its renders, with the
//! kernel ready (compilation is reported on its own, [`CompileReport`]). The Vulkan runners go
//! through [`crate::render::VulkanRenderer::render`] (tiles, the scene's culling); the hand-written
//! kernels (`shaders/bench/optimised_seed.comp`, `shaders/bench/baseline_spheres.comp`) are
//! dispatched in the same tiles. Every runner's image is compared with the specialised kernel's,
//! so the ratios compare renders of the same picture ([`Agreement`]); a hand-written kernel whose
//! picture differs ([`HAND_DIFFER_PERCENT`]) fails its case's target.
//!
//! Ratios are taken within the run; [`BenchReport::targets`] checks the project's targets
//! (specialised ≥ 1.0× hand-written, the seed's GPU time ≥ 5× faster than the naive algorithm's,
//! Vulkan ≥ 2× CPU, specialised ≥ 1.2× all-features on a
//! sphere-only scene, 4096 primitives ≤ 20× the cost of 16).

mod model;
mod output;
mod run;

pub use model::*;
pub use run::*;
