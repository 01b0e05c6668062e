//! Subcommands of the `sdfmarch` binary that build reports (one file each).
pub mod bench;
pub mod compare;
pub mod profile;
pub mod stability;
pub mod tradeoff;
