//! The plan: what both backends execute, derived from the scene and shared by the CPU reference
//! ([`crate::cpu`]) and the GLSL emitter ([`crate::codegen`]): the one lowering of the scene tree
//! ([`lower`] into [`tree`], in the marcher's scalar [`crate::precision::real`] and vector [`crate::precision::vec3`]), the culling
//! plan of unions and the per-node lower bounds ([`cull`]), the scene-aware plan of primary rays
//! ([`march`]), the neighbours of a repetition ([`repeat`]), the end of shadow rays that have left the scene ([`shadow`]), the range reduction of angles
//! ([`trig`]), the camera basis ([`view`]), and the constants both use.

pub mod cull;
pub mod cylinder;
pub mod lower;
pub mod march;
pub mod repeat;
pub mod shadow;
pub mod spheres;
pub mod tree;
pub mod trig;
pub mod view;

use glam::{DQuat, DVec3};

/// Coordinates beyond this are treated as infinite (GLSL has no infinity literal; the generated
/// kernel uses the same cap).
pub const BIG: f64 = 1e30;

/// The inverse rotation of an axis–angle, as matrix rows (shared with codegen).
pub fn inverse_rotation_rows(axis: DVec3, degrees: f64) -> [DVec3; 3] {
    let q = DQuat::from_axis_angle(axis.normalize(), degrees.to_radians()).inverse();
    let m = glam::DMat3::from_quat(q).transpose();
    [m.x_axis, m.y_axis, m.z_axis]
}
