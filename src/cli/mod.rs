//! The commands of the `sdfmarch` binary, one file each, and the flags they share (`args`).
pub mod args;
pub mod bench;
pub mod compare;
pub mod devices;
pub mod exit;
pub mod info;
pub mod probe;
pub mod profile;
pub mod render;
pub mod signals;
pub mod stability;
pub mod tradeoff;
