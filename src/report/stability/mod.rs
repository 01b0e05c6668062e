//! The `stability` report: the stiff and extreme scenes of `scenes/stiff/` and `scenes/extreme/`
//! rendered on the GPU (f32, f64) and the CPU (f32, f64), each render measured against the CPU
//! f64 render (the reference):
//!
//! - **NaN/Inf**: colour channels that are not finite;
//! - **holes**: pixels the reference hits and the render misses, inside the reference's coverage
//!   (all eight neighbours hit in the reference); misses on the reference's silhouette are
//!   counted apart as **edge misses** (a last-bit difference can flip a silhouette pixel), and
//!   pixels the render hits where the reference misses as **ghosts**;
//! - **out of steps**: rays that ran out of marching steps;
//! - **overshoots**: rays with a step that landed inside a surface (scaled distance below
//!   `-epsilon(t)` after a step), counted by the CPU marcher
//!   ([`crate::cpu::Shader::march_diagnostic`]) and by the diagnostic GPU kernel
//!   ([`crate::render::diagnostics`]), which mirror each other;
//! - **fallbacks**: hits whose normal estimate was degenerate and fell back to the reversed ray;
//! - the interior colour and depth error against the reference (the far-distance error of f32);
//! - **GPU against CPU** agreement in each precision, with the bounds of `tests/gpu_vs_cpu.rs`.
//!
//! Cases whose Lipschitz bound exceeds 1 are also rendered with Lipschitz handling off (CPU and
//! GPU, f32), which shows what the handling prevents. [`StabilityReport::table`] prints the
//! report, [`StabilityReport::to_json`] writes it.
//!
//! The [`trig_study`] renders a twisted column whose angles reach far beyond [−π, π] with a
//! model of the least accurate conformant device (sin/cos only good on [−π, π]), with and
//! without the range reduction of [`crate::plan::trig`].

mod model;
mod output;
mod run;

pub use model::*;
pub use run::*;
