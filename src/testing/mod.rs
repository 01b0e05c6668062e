//! Test inputs shared by the test suite, the examples and the fuzz script: a catalogue of scenes
//! that each exercise one feature ([`catalog`]), a seeded random-scene generator and the one
//! random number generator of the project ([`random`]), and the scene-file fuzzer ([`fuzz`]).
//! Compiled with the `testing` feature (on for every test, bench and example through the crate's
//! dev-dependency on itself), so that the library proper carries none of it.

pub mod catalog;
pub mod fuzz;
pub mod random;
