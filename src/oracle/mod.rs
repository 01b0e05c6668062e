//! An independent oracle: an f64 reference that shares no code with the plan the renderers share
//! (no `cpu::program` lowering, no analysis, bounds, culling, Lipschitz scaling, far-field
//! rescaling, precision guards or relaxation). It reads the scene model only:
//!
//! - [`field`]: its own evaluator of the scene tree, written from the model's definitions;
//! - [`trace`]: each ray's first surface from the *sign* of the field (dense samples, then
//!   bisection), so a distance wrong in magnitude cannot move it; normals from the gradient;
//! - [`analytic`]: exact ray intersections for scenes of spheres, planes and boxes under unions,
//!   translations and materials, to check the sampling itself;
//! - [`shade`]: the documented lighting model on its field;
//! - [`check`]: a renderer's frame against the oracle's image, pixel by pixel, with the reason
//!   of every disagreement; [`relate`]: two frames against each other (metamorphic relations);
//! - [`generate`]: random scenes covering the grammar; [`reduce`]: shrinking a failing scene.
//!
//! It is slow on purpose (hundreds to thousands of field samples per ray) and used at small image
//! sizes. What it can miss, and how the test scenes stay clear of that: `docs/correctness.md`.

pub mod analytic;
pub mod camera;
pub mod check;
pub mod field;
pub mod generate;
pub mod reduce;
pub mod relate;
pub mod scenes;
pub mod shade;
pub mod trace;

use glam::DVec3;
use rayon::prelude::*;

use crate::frame::{Frame, NO_MATERIAL, Outcome};
use crate::scene::{Material, Scene};
pub use camera::Rays;
pub use field::{Field, Sample};
pub use trace::{Crossing, Spacing};

/// Errors of the oracle layer.
#[derive(Debug, thiserror::Error)]
pub enum OracleError {
    /// The scene is not valid.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A regression scene file could not be read or parsed.
    #[error("{path}: {message}")]
    Regression {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
}

/// Result of the oracle layer.
pub type Result<T, E = OracleError> = std::result::Result<T, E>;

/// Where a primary ray first meets a surface, as the oracle finds it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// Distance along the ray.
    pub t: f64,
    /// Uncertainty of `t` (width of the final bisection bracket).
    pub bracket: f64,
    /// The surface point.
    pub point: DVec3,
    /// Unit normal from the field's gradient (the reversed ray where the gradient vanishes).
    pub normal: DVec3,
    /// Length of the field's gradient at the point.
    pub gradient_norm: f64,
    /// The field's derivative along the ray at the point (negative when entering).
    pub slope: f64,
    /// The oracle's material id ([`Field::material`]).
    pub material: u32,
}

/// One pixel of an [`OracleImage`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OraclePixel {
    /// The unit ray direction.
    pub dir: DVec3,
    /// The first surface, `None` for a miss.
    pub hit: Option<SurfaceHit>,
    /// Linear colour (the surface shaded, or the background); `None` when not shaded.
    pub rgb: Option<DVec3>,
}

/// The oracle's picture of a scene: per pixel hit, depth, normal, material and colour.
#[derive(Debug, Clone, PartialEq)]
pub struct OracleImage {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, row-major from the top left.
    pub pixels: Vec<OraclePixel>,
}

impl OracleImage {
    /// The pixel at (x, y).
    pub fn at(&self, x: u32, y: u32) -> &OraclePixel {
        &self.pixels[y as usize * self.width as usize + x as usize]
    }

    /// Number of pixels whose ray hits a surface.
    pub fn hit_count(&self) -> usize {
        self.pixels.iter().filter(|p| p.hit.is_some()).count()
    }

    /// The image as a [`Frame`] (colour, depth, normal, outcome; materials as the oracle's ids),
    /// to be written with the output module.
    pub fn to_frame(&self) -> Frame {
        let mut f = Frame::new(self.width, self.height);
        for (i, p) in self.pixels.iter().enumerate() {
            let c = p.rgb.unwrap_or(DVec3::ZERO).as_vec3();
            let hit = p.hit.is_some();
            f.color[i] = [c.x, c.y, c.z, if hit { 1.0 } else { 0.0 }];
            if let Some(h) = p.hit {
                f.depth[i] = h.t as f32;
                f.normal[i] = h.normal.as_vec3().to_array();
                f.material[i] = h.material;
                f.outcome[i] = Outcome::Hit;
            } else {
                f.material[i] = NO_MATERIAL;
            }
        }
        f
    }
}

/// The oracle of one scene.
#[derive(Debug, Clone)]
pub struct Oracle {
    scene: Scene,
    field: Field,
    spacing: Spacing,
}

impl Oracle {
    /// The oracle of a (valid) scene with the scene's default spacing
    /// ([`Spacing::for_scene`]).
    pub fn new(scene: &Scene) -> Result<Oracle> {
        scene.validate()?;
        Ok(Oracle {
            scene: scene.clone(),
            field: Field::new(&scene.root),
            spacing: Spacing::for_scene(scene),
        })
    }

    /// The same oracle with another sample spacing.
    pub fn with_spacing(mut self, spacing: Spacing) -> Oracle {
        self.spacing = spacing;
        self
    }

    /// The scene.
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The field.
    pub fn field(&self) -> &Field {
        &self.field
    }

    /// The sample spacing.
    pub fn spacing(&self) -> &Spacing {
        &self.spacing
    }

    /// The material of an oracle material id.
    pub fn material(&self, id: u32) -> &Material {
        self.field.material(id)
    }

    /// The primary rays for an image size.
    pub fn rays(&self, width: u32, height: u32) -> Rays {
        Rays::new(&self.scene.camera, width, height)
    }

    /// The scene's length scale: the distance from the eye to the camera target.
    pub fn framing(&self) -> f64 {
        (self.scene.camera.target - self.scene.camera.eye).length()
    }

    /// The first crossing of the ray `ro + t·rd` for `t ∈ [0, far]`.
    pub fn trace(&self, ro: DVec3, rd: DVec3) -> Option<Crossing> {
        let far = self.scene.settings.far;
        trace::first_crossing(&self.field, ro, rd, 0.0, far, &self.spacing)
    }

    /// Gradient step at p: `1e-6 · max(framing, |p|)`.
    fn gradient_step(&self, p: DVec3) -> f64 {
        1e-6 * self.framing().max(p.length())
    }

    /// The field's gradient at p.
    pub fn gradient(&self, p: DVec3) -> DVec3 {
        trace::gradient(&self.field, p, self.gradient_step(p))
    }

    /// The surface hit of a crossing of the ray from the eye along `rd`.
    fn surface_hit(&self, rd: DVec3, c: &Crossing) -> SurfaceHit {
        let point = self.scene.camera.eye + rd * c.t;
        let g = self.gradient(point);
        let len = g.length();
        let normal = if len > 1e-12 && len.is_finite() {
            g / len
        } else {
            -rd
        };
        SurfaceHit {
            t: c.t,
            bracket: c.bracket,
            point,
            normal,
            gradient_norm: len,
            slope: g.dot(rd),
            material: c.outside.mat,
        }
    }

    /// The oracle's pixel (x, y) of a `rays` image; shaded when `shade`.
    pub fn pixel(&self, rays: &Rays, x: u32, y: u32, shade: bool) -> OraclePixel {
        let dir = rays.dir(x, y);
        let hit = self.trace(rays.eye, dir).map(|c| self.surface_hit(dir, &c));
        let rgb = shade.then(|| match &hit {
            None => shade::background(&self.scene, dir),
            Some(h) => shade::surface(
                &self.scene,
                &self.field,
                &self.spacing,
                h.point,
                h.normal,
                dir,
                h.material,
                h.t,
            ),
        });
        OraclePixel { dir, hit, rgb }
    }

    /// The oracle's image at a size (rows in parallel); shaded when `shade`.
    pub fn render(&self, width: u32, height: u32, shade: bool) -> OracleImage {
        let rays = self.rays(width, height);
        let pixels = (0..height)
            .into_par_iter()
            .flat_map_iter(|y| (0..width).map(move |x| (x, y)))
            .map(|(x, y)| self.pixel(&rays, x, y, shade))
            .collect();
        OracleImage {
            width,
            height,
            pixels,
        }
    }
}
