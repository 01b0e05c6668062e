//! The `tradeoff` report: the error of the marcher's settings against their GPU run time, for one
//! scene.
//!
//! A [`Sweep`] lists values for each setting ([`SweepAxis`]): max steps, hit epsilon,
//! over-relaxation ω (Keinert et al. 2014, with its fallback), Lipschitz division on or off, the
//! normal method, the AO sample count, the precision and the kernel variant. The axes named in
//! [`Sweep::grid`] are combined as a full product; every other axis is varied one value at a time
//! around the baseline (the scene's own settings, f32, specialised kernel). Each [`Config`] is
//! rendered on a Vulkan device and compared with a **reference**: the CPU f64 render of the same
//! scene with the marching made tight ([`ReferenceSettings`]: many steps, a small hit epsilon,
//! Lipschitz division on, no relaxation; shading as the scene asks). The reference is computed
//! once and cached on disk ([`reference()`], [`cache_dir`]), keyed by the scene's content hash, the
//! image size and the reference settings.
//!
//! For each configuration [`run()`] measures the GPU time (timestamp queries: the median over
//! repeats of [`crate::gpu::Timing::gpu_sum_ns`], the sum of the tiles' dispatch times; repeats
//! go round-robin over the configurations so slow drift of the machine affects all alike) and
//! the errors against the reference ([`Errors`]): RMSE, max abs, wrong pixels, hole pixels (the
//! reference hit, the configuration did not) and mean steps per pixel. [`pareto_front`] marks the
//! configurations that no other one dominates in (time, error). The [`Tradeoff`] prints as a
//! table and writes CSV, JSON and a log–log plot (PNG and SVG) with the front highlighted.
//!
//! ```
//! use sdfmarch::report::tradeoff::{Config, Sweep, pareto_front};
//! use sdfmarch::scene::Scene;
//!
//! let scene = Scene::seed();
//! let baseline = Config::of_scene(&scene);
//! let sweep = Sweep { max_steps: vec![32, 64, 128], ..Sweep::none() };
//! let configs = sweep.configurations(&baseline);
//! assert_eq!(configs[0], baseline);
//! assert_eq!(configs.len(), 4);
//! // (time, error): the second point is slower and worse than the first.
//! assert_eq!(pareto_front(&[(1.0, 0.1), (2.0, 0.2), (3.0, 0.01)]), vec![true, false, true]);
//! ```

mod model;
mod output;
mod run;
mod sweep;

pub use model::*;
pub use run::*;
pub use sweep::*;

#[cfg(test)]
mod tests;
