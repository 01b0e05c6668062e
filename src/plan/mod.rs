//! The plan: what both backends execute, derived from the scene and shared by the CPU reference
//! ([`crate::cpu`]) and the GLSL emitter ([`crate::codegen`]): the culling plan of unions and the
//! per-node lower bounds ([`cull`]), the camera basis ([`view`]).

pub mod cull;
pub mod view;
