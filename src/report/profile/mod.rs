//! The `profile` report: sweeps workgroup sizes × tile sizes for one scene and image size on
//! one device, times each configuration with timestamp queries, and ranks them.
//!
//! Every configuration is checked before any work is submitted ([`configurations`]): workgroups
//! against `maxComputeWorkGroupSize`/`maxComputeWorkGroupInvocations` (through
//! [`crate::render::validate_workgroup`]), tiles against zero sizes and the image, and every pair
//! against the device's dispatch limits (through [`crate::render::Context::plan`]). Then one
//! pipeline per workgroup is built (spec constants), every configuration is warmed up (`warmup`
//! renders) and timed over `repeats` renders. The timed renders go round-robin over the
//! configurations (repeat 1 of every configuration, then repeat 2, ...), so a slow drift of the
//! machine (another process, clock changes) spreads over all configurations instead of biasing the
//! last ones.
//!
//! Every render of every configuration is compared, bit for bit, with the first render of the
//! default configuration ([`default_configuration`]): the dispatch size must never change the
//! image, and [`Entry::differing_pixels`] says whether it did.
//!
//! Times per configuration ([`Entry`]): the frame's GPU time (first dispatch start to last
//! dispatch end, from timestamps), the kernel time (the sum of the dispatches' own times), the
//! host wall time of the dispatch (setup, submissions, fence waits, read-back), as median, min
//! and max over the repeats; rays per second; and two per-dispatch overheads, defined in
//! [`Entry::host_overhead_per_dispatch_ns`] and [`Entry::gpu_gap_per_dispatch_ns`]. Across
//! configurations, [`Profile::overhead_wall`]/[`Profile::overhead_gpu`] estimate the cost of one
//! more dispatch by a regression of time against the number of dispatches at a fixed image
//! ([`OverheadFit`]).
//!
//! The [`Profile`] is plain data: [`Profile::table`] prints it ranked, [`Profile::to_csv`] and
//! [`Profile::to_json`] serialise it, [`Profile::heat_map`] draws workgroup × tile as a PNG, and
//! [`Profile::tuning_entry`] makes the tuning cache entry of the best configuration.

mod model;
mod output;
mod run;

pub use model::*;
pub use run::*;

#[cfg(test)]
mod tests;
