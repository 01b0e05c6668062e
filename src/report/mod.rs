//! Reports built on the renderer: each builds a plain data struct, then prints a table and writes
//! JSON/CSV/plots from it.

pub mod bench;
pub mod common;
pub mod compare;
pub mod probe;
pub mod profile;
pub mod stability;
pub mod tradeoff;
