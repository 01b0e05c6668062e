//! The primary rays of a scene's camera, derived from the scene model's definition of
//! [`Camera`]: a pinhole at `eye` looking at `target`, `up` the up direction (made orthogonal),
//! `fov` the vertical field of view, square pixels, rays through the pixel centres, row 0 at the
//! top. The renderers use the same convention (`view.rs`, the CPU reference's `ray_dir`); this is
//! a second, independent derivation of it.

use glam::DVec3;

use crate::scene::Camera;

/// The rays of a camera for an image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rays {
    /// The eye (origin of every primary ray).
    pub eye: DVec3,
    forward: DVec3,
    right: DVec3,
    up: DVec3,
    tan_half: f64,
    width: u32,
    height: u32,
}

impl Rays {
    /// The rays of `camera` for a `width × height` image.
    pub fn new(camera: &Camera, width: u32, height: u32) -> Rays {
        let forward = (camera.target - camera.eye).normalize();
        // right = up × forward: with up = +y and forward = +z, right is +x.
        let right = camera.up.cross(forward).normalize();
        let up = forward.cross(right);
        Rays {
            eye: camera.eye,
            forward,
            right,
            up,
            tan_half: (camera.fov.to_radians() / 2.0).tan(),
            width,
            height,
        }
    }

    /// The unit direction of the ray through the centre of pixel (x, y): the image plane at unit
    /// distance spans `±tan(fov/2)` vertically and `±tan(fov/2) · width/height` horizontally.
    pub fn dir(&self, x: u32, y: u32) -> DVec3 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let u = ((f64::from(x) + 0.5) / w * 2.0 - 1.0) * self.tan_half * w / h;
        let v = (1.0 - (f64::from(y) + 0.5) / h * 2.0) * self.tan_half;
        (self.forward + self.right * u + self.up * v).normalize()
    }

    /// The angle between the rays of neighbouring pixels at the image centre (radians).
    pub fn pixel_angle(&self) -> f64 {
        2.0 * self.tan_half / f64::from(self.height)
    }
}
