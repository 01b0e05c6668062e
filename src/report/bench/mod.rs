//! The `bench` report: rays per second of the Vulkan backend (specialised, all-features and
//! naive kernels), the CPU reference, a hand-written kernel and its hand-written scalar CPU
//! port ([`CpuPort`], rayon over rows like the reference), measured in one run on one
//! machine, for the seed scene and for scenes of growing primitive count at equal screen coverage
//! ([`scaled_scene`]); compile times, cold and with warm caches, measured in new `render`
//! processes ([`RenderProcess`]).
//!
//! Each case renders every runner once untimed (compilation, pipeline creation, first touch of
//! memory), then times `repeats` renders round-robin over the runners, so a drift of the machine
//! spreads over all of them; a runner's time is the median host wall time of its renders, with the
//! kernel ready (compilation is reported on its own, [`CompileReport`]). The Vulkan runners go
//! through [`crate::render::VulkanRenderer::render`] (tiles, the scene's culling); the hand-written
//! kernels (`shaders/bench/optimised_seed.comp`, `shaders/bench/baseline_spheres.comp`) are
//! dispatched in the same tiles. Then every runner renders the case once more, untimed, at a
//! reduced size ([`oracle_size`]), and the independent oracle judges that picture with the
//! compare report's judge ([`judge_frame`]): a runner whose picture it calls wrong
//! ([`Verdict::Wrong`]: more than [`ORACLE_WRONG_PERCENT`] of the pixels wrong, or pixels not
//! computed) fails its case, whoever wrote its kernel; near misses are reported. Each image is
//! also shown against the specialised kernel's ([`Agreement`]), for information.
//!
//! Ratios are taken within the run (the CPU reference's time over the port's, per case, is
//! reported beside them, informational: [`Case::cpu_reference_over_port`]); [`targets()`]
//! checks the project's targets (no wrong picture
//! in any case, specialised ≥ 1.0× hand-written, the seed's GPU time ≥ 5× faster than the naive
//! algorithm's, Vulkan ≥ 2× CPU on the seed and ≥ 1.0× at 256, 4096 and 16384 primitives,
//! specialised ≥ 1.2× all-features on a sphere-only scene, 4096 primitives ≤ 10× the cost of 16).

mod cpu_port;
mod model;
mod output;
mod process;
mod run;
mod sphere_bvh;
mod targets;
mod verdict;

pub use cpu_port::*;
pub use model::*;
pub use process::RenderProcess;
pub use run::*;
pub use sphere_bvh::*;
pub use targets::*;
pub use verdict::*;
