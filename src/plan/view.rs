//! The camera basis and the ray of a pixel, shared by every backend.

use glam::DVec3;

use crate::scene::Camera;

/// An orthonormal camera basis with the image-plane scale, computed once in f64 on the host.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// Eye position.
    pub eye: DVec3,
    /// Unit view direction.
    pub forward: DVec3,
    /// Unit right vector.
    pub right: DVec3,
    /// Unit up vector (orthogonal to forward and right).
    pub up: DVec3,
    /// tan(fov / 2).
    pub tan_half: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

impl View {
    /// The view of a camera for an image size.
    pub fn new(camera: &Camera, width: u32, height: u32) -> View {
        let forward = (camera.target - camera.eye).normalize();
        let right = camera.up.cross(forward).normalize();
        let up = forward.cross(right);
        View {
            eye: camera.eye,
            forward,
            right,
            up,
            tan_half: (camera.fov.to_radians() * 0.5).tan(),
            width,
            height,
        }
    }

    /// Horizontal scale of the image plane: tan(fov/2) · width / height.
    pub fn u_scale(&self) -> f64 {
        self.tan_half * f64::from(self.width) / f64::from(self.height)
    }

    /// Angular size of a pixel (radians per pixel, at the centre): the cone slope used for
    /// pixel-footprint epsilons.
    pub fn pixel_angle(&self) -> f64 {
        2.0 * self.tan_half / f64::from(self.height)
    }
}
