//! The `probe` report: how a device's builtins compare with f64 and with the Vulkan
//! specification's precision requirements, and the driver properties that change results.
//!
//! A probe kernel (`shaders/test/builtin_probe.comp`) evaluates every builtin the kernels use —
//! `sin`, `cos`, `pow`, `exp`, `log`, `sqrt`, `inversesqrt`, division, `normalize` — on inputs
//! the host chose, by range; the host measures each result against f64, as absolute error and in
//! the specification's ULPs, and checks it against the specification's bound at its input
//! ([`spec`]). The kernel's own software f32 versions of sin, cos and pow (`shaders/lib/fsoft.glsl`,
//! used by kernels with [`crate::render::SoftBuiltins`]) are measured beside them. It also checks
//! whether `precise` (SPIR-V `NoContraction`) keeps `a * b + c` from being fused, whether
//! subnormals survive, and the driver's loop limiter ([`crate::render::Context::loop_limit`]).
//!
//! ```no_run
//! use sdfmarch::render::{Context, GpuOptions};
//! use sdfmarch::report::probe;
//!
//! let ctx = Context::new(&GpuOptions::default()).unwrap();
//! let report = probe::probe(&ctx, &mut |_| {}).unwrap();
//! print!("{}", probe::table(&report));
//! assert!(report.max_abs("sin").unwrap() <= 2f64.powi(-11));
//! ```

mod cases;
mod model;
mod output;
mod run;
pub mod spec;

pub use model::*;
pub use output::*;
pub use run::*;
