//! The `compare` report: one scene rendered on several *sides* (Vulkan devices, Vulkan drivers
//! given by their ICD manifest, sides with extra environment, the CPU reference in f32 or f64),
//! every pair of frames diffed with [`crate::frame::diff`] (the same metrics the tests use), with a
//! difference heat map per pair, a contact sheet, a JSON report and a printed table.
//!
//! # Sides
//!
//! A side is written `[LABEL=]SPEC`:
//!
//! | `SPEC` | renders |
//! |---|---|
//! | `cpu`, `cpu:f32`, `cpu:f64` | the CPU reference, in the given precision (`cpu`: the comparison's precision) |
//! | `vulkan` | the default Vulkan device (discrete, integrated, virtual, CPU, in that order) |
//! | `vulkan:DEVICE` | the Vulkan device with that index, or whose name contains `DEVICE` |
//! | `icd:MANIFEST[:DEVICE]` | the default device (or `DEVICE`) of the driver whose ICD manifest (`.json`) is `MANIFEST`, in a child process whose loader sees only that driver (`VK_DRIVER_FILES` and `VK_ICD_FILENAMES` set to the manifest) |
//! | `env:K=V[,K=V...]:SPEC` | `SPEC` in a child process with these extra environment variables (values cannot hold `:` or `,`) |
//!
//! `LABEL` names the side in the table and files (it cannot contain `:` or `=`); without one the
//! label is the spec itself (for `icd:` sides, `icd:` and the manifest's file name). Child
//! processes run the same `sdfmarch` executable (`compare --child-job FILE`, hidden): the parent
//! writes the job (the scene as RON with its content hash, the size and the settings), the child
//! renders, writes the frame ([`crate::frame::codec`]) and its device description, and reports which
//! of the variables it was given it saw; the parent checks the scene hash and the variables.
//!
//! Every side renders the same scene at the same size with the same settings
//! ([`CompareSettings`]); [`SideInfo`] records each side's device, driver and version.
//!
//! ```
//! use sdfmarch::report::compare::{Side, Target};
//!
//! let s: Side = "lvp128=env:LP_NATIVE_VECTOR_WIDTH=128:vulkan:llvmpipe".parse().unwrap();
//! assert_eq!(s.label, "lvp128");
//! assert_eq!(s.target, Target::Vulkan { device: Some("llvmpipe".into()) });
//! assert_eq!(s.env, [("LP_NATIVE_VECTOR_WIDTH".to_string(), "128".to_string())]);
//! assert!(s.in_child());
//! assert!("vulkan:".parse::<Side>().is_err());
//! ```

mod child;
mod explain;
mod frames;
mod model;
mod output;
mod pairs;
mod run;
mod select;

pub use child::run_child_job;
use child::*;
pub use explain::*;
pub use frames::*;
pub use model::*;
pub use output::*;
pub use pairs::*;
pub use run::*;
pub use select::*;

#[cfg(test)]
mod tests;
