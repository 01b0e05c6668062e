//! Subcommands of the `sdfmarch` binary that build reports (one file each).
pub mod tradeoff;
pub mod compare;
pub mod profile;
