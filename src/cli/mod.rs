//! The commands of the `sdfmarch` binary, one file each, and the flags they share (`args`).
pub mod args;
pub mod bench;
pub mod budget;
pub mod compare;
pub mod devices;
pub mod exit;
pub mod info;
pub mod merge;
pub mod multidevice;
pub mod probe;
pub mod profile;
pub mod quiet;
pub mod render;
pub mod render_report;
pub mod signals;
pub mod stability;
pub mod tradeoff;
