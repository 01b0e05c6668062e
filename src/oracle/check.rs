//! A renderer's frame against the oracle, pixel by pixel.
//!
//! A sphere tracer stops at the first point where its (scaled) distance falls below its hit
//! epsilon: before the surface, by at most about `L · ε(t) / |∇f|` (L the divisor of its steps),
//! and never behind it when its distance bound holds. So each pixel is judged by what the
//! renderer may legitimately do, with the oracle's signs as the truth:
//!
//! | renderer | oracle | verdict |
//! |---|---|---|
//! | hit at t | hit at t₀, `t₀ − band ≤ t ≤ t₀ + after` | agree (material checked) |
//! | hit at t | hit farther, or no hit | near miss when a solid lies within the stop radius of its point or the field there is below `S · L · ε(t)`, else **phantom** |
//! | hit at t | hit nearer than `t − after` | **overshoot** (it stepped into or through a solid) |
//! | miss (far) | hit | **missed**, unless the surface is at the far plane |
//! | out of steps | hit | out of steps (counted apart) |
//! | loop limit (the device's) | any | counted with the rays out of steps |
//! | miss | no hit | agree |
//!
//! with `ε(t) = max(floor, rel · t) + K · ε_mach · (|eye| + t + m(p)) + 2 · ε_f32 · t` (the
//! last term the f32 depth of a frame; the settings' epsilon
//! plus K machine epsilons of the magnitudes the renderer rounds, m(p) the largest coordinate
//! the evaluation at p computes with in world units, [`super::Field::magnitude`] — a precision
//! guard that raises the epsilon to what the precision resolves stays inside this, one that
//! raises it further does not), the stop radius `r = S · L · ε(t) / min(max(|∇f|, G), 1)` and
//! the band `r / max(|slope|, Σ)` along the ray. L is the renderer's divisor held to at most
//! [`LIPSCHITZ_SLACK`] times the oracle's own bound of the renderer's scene
//! ([`Tolerance::of`]): a divisor the scene does not need excuses nothing more.
//!
//! The second test of a near miss — the oracle's field at the renderer's point below
//! `S · L · ε(t)` — accepts what a Lipschitz-bounded tracer does by design: its hit test
//! bounds the field, not the distance, and where a warp compresses space (a twist's inverse
//! stretches by up to L) the surface may lie up to `L · f` away. It judges the renderer's stop by
//! the scene model's field instead of the renderer's own: a renderer field too small (a guard or
//! rescaling that shrinks it) shows as a phantom.

use glam::DVec3;

use super::trace::{materials_within, surface_within};
use super::{Oracle, OracleImage, shade::settings_epsilon};
use crate::frame::{Frame, Outcome};
use crate::scene::Material;

/// K: machine epsilons of the magnitudes involved allowed for a renderer's rounding.
pub const ROUNDING_ULPS: f64 = 8.0;
/// S: slack of the stop radius over `L · ε / |∇f|`.
pub const STOP_SLACK: f64 = 2.0;
/// How far above the oracle's own Lipschitz bound of a scene ([`super::field::lipschitz_bound`])
/// a renderer's divisor still widens what it is excused: a divisor beyond this many times the
/// scene's need is the renderer's looseness, and its stops that far before a surface are its
/// errors. (The tolerance took the scene analysis's bound as given, the one the renderers'
/// plan divides by, so when the analysis inflated it — 40 nested twists of a unit sphere gave
/// 7·10³² — a frame of hits at the camera passed as 4728 near misses.)
pub const LIPSCHITZ_SLACK: f64 = 4.0;
/// G: the smallest gradient norm the stop radius divides by.
pub const GRADIENT_FLOOR: f64 = 0.25;
/// Σ: the smallest |slope| (cosine of incidence for a distance) the band divides by.
pub const SLOPE_FLOOR: f64 = 0.05;

/// What a renderer may do, for [`against`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// The divisor of the renderer's steps (the scene's Lipschitz bound, or 1 without
    /// Lipschitz scaling).
    pub lipschitz: f64,
    /// The machine epsilon of the renderer's precision.
    pub machine_epsilon: f64,
}

impl Tolerance {
    /// What a renderer of `scene` may do: it divides its steps by the scene's Lipschitz bound
    /// (with [`crate::scene::Settings::lipschitz`] on; else 1), held to at most
    /// [`LIPSCHITZ_SLACK`] times the oracle's own bound of the same tree
    /// ([`super::field::lipschitz_bound`]): the renderer's scene, which a relation may have
    /// rewritten (a sphere twisted needs its twist's bound, the plain sphere does not).
    pub fn of(scene: &crate::scene::Scene, machine_epsilon: f64) -> Tolerance {
        Tolerance::with_lipschitz(scene, scene.settings.lipschitz, machine_epsilon)
    }

    /// [`Tolerance::of`] a render of `scene` with Lipschitz division on or off as `lipschitz`
    /// says, whatever its settings (the stability report renders each case both ways).
    pub fn with_lipschitz(
        scene: &crate::scene::Scene,
        lipschitz: bool,
        machine_epsilon: f64,
    ) -> Tolerance {
        let lipschitz = if lipschitz {
            let own = LIPSCHITZ_SLACK * super::field::lipschitz_bound(&scene.root);
            scene.analyse().lipschitz().min(own)
        } else {
            1.0
        };
        Tolerance {
            lipschitz,
            machine_epsilon,
        }
    }
}

/// How one pixel disagrees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum IssueKind {
    /// The renderer hit where no solid lies within its stop radius.
    Phantom,
    /// The renderer's hit lies behind the oracle's first surface.
    Overshoot,
    /// The renderer missed a surface the oracle finds.
    Missed,
    /// The renderer ran out of steps where the oracle finds a surface.
    OutOfSteps,
    /// The device ended the kernel's loops before the pixel was done (a driver's loop
    /// limiter), and the kernel said so instead of drawing ([`Outcome::LoopLimit`]).
    LoopLimit,
    /// The renderer's material is none of those found around its hit point.
    Material,
    /// The renderer's colour or depth is not finite.
    NonFinite,
}

/// One disagreeing pixel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PixelIssue {
    /// Column.
    pub x: u32,
    /// Row.
    pub y: u32,
    /// What is wrong.
    pub kind: IssueKind,
    /// The renderer's depth where it hit.
    pub renderer_t: Option<f64>,
    /// The oracle's depth where it hits.
    pub oracle_t: Option<f64>,
    /// By how much: the depth difference, or for a phantom the probe radius that found nothing.
    pub by: f64,
}

/// The verdict over a frame.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct OracleReport {
    /// Pixels compared.
    pub pixels: usize,
    /// Pixels where both agree (hit within the band with the right material, or both miss).
    pub agree: usize,
    /// Hits the renderer took within its stop radius of a solid the ray does not reach first.
    pub near_miss: usize,
    /// Material differences explained by a material boundary within the stop radius.
    pub material_edge: usize,
    /// Largest |depth difference| over agreeing hits.
    pub max_depth_error: f64,
    /// Rays out of steps where the oracle finds a surface, and pixels the device reported
    /// unfinished (its loop limiter).
    pub out_of_steps: Vec<PixelIssue>,
    /// Everything else that disagrees.
    pub failures: Vec<PixelIssue>,
    /// Per pixel (row-major): true where the renderer stopped short of the oracle's surface
    /// within its tolerance (a near miss), at a material edge, or out of steps — where two
    /// renders of the same surfaces may legitimately differ ([`super::relate::geometry`]).
    pub excused: Vec<bool>,
}

impl OracleReport {
    /// True when nothing disagrees and at most `steps_allowed` rays ran out of steps.
    pub fn passes(&self, steps_allowed: usize) -> bool {
        self.failures.is_empty() && self.out_of_steps.len() <= steps_allowed
    }
}

impl std::fmt::Display for OracleReport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(
            f,
            "{} pixels: {} agree, {} near misses, {} material edges, {} out of steps, {} wrong \
             (largest depth error where they agree {:.3e})",
            self.pixels,
            self.agree,
            self.near_miss,
            self.material_edge,
            self.out_of_steps.len(),
            self.failures.len(),
            self.max_depth_error
        )?;
        for i in self.failures.iter().chain(&self.out_of_steps).take(12) {
            let t = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.6}"));
            writeln!(
                f,
                "  pixel ({}, {}): {:?}, renderer t {}, oracle t {}, by {:.3e}",
                i.x,
                i.y,
                i.kind,
                t(i.renderer_t),
                t(i.oracle_t),
                i.by
            )?;
        }
        Ok(())
    }
}

impl Oracle {
    /// The epsilon a renderer of machine epsilon `eps_mach` may stop within at distance t,
    /// point p (see the module documentation).
    pub fn stop_epsilon(&self, t: f64, p: DVec3, eps_mach: f64) -> f64 {
        let eye = self.scene().camera.eye.length();
        let m = self.field().magnitude(p).max(p.length());
        // Frames store depth in f32: the point rebuilt from it is off by up to an f32 ulp of t.
        let depth = 2.0 * f64::from(f32::EPSILON) * t.abs();
        settings_epsilon(self.scene(), t) + ROUNDING_ULPS * eps_mach * (eye + t.abs() + m) + depth
    }

    /// The stop radius at a renderer's hit point p, distance t.
    pub fn stop_radius(&self, t: f64, p: DVec3, tol: &Tolerance) -> f64 {
        let g = self.gradient(p).length().clamp(GRADIENT_FLOOR, 1.0);
        STOP_SLACK * tol.lipschitz * self.stop_epsilon(t, p, tol.machine_epsilon) / g
    }
}

/// Judges `frame` (whose material ids index `materials`) against the oracle's image of the same
/// scene and size.
pub fn against(
    oracle: &Oracle,
    image: &OracleImage,
    frame: &Frame,
    materials: &[Material],
    tol: &Tolerance,
) -> OracleReport {
    assert_eq!((frame.width, frame.height), (image.width, image.height));
    let mut r = OracleReport {
        pixels: frame.len(),
        excused: vec![false; frame.len()],
        ..OracleReport::default()
    };
    for y in 0..frame.height {
        for x in 0..frame.width {
            judge(oracle, image, frame, materials, tol, x, y, &mut r);
        }
    }
    r
}

#[allow(clippy::too_many_arguments)]
fn judge(
    oracle: &Oracle,
    image: &OracleImage,
    frame: &Frame,
    materials: &[Material],
    tol: &Tolerance,
    x: u32,
    y: u32,
    r: &mut OracleReport,
) {
    let i = frame.index(x, y);
    let o = image.at(x, y);
    let eye = oracle.scene().camera.eye;
    let far = oracle.scene().settings.far;
    let t = f64::from(frame.depth[i]);
    let issue = |kind, renderer_t, by| PixelIssue {
        x,
        y,
        kind,
        renderer_t,
        oracle_t: o.hit.map(|h| h.t),
        by,
    };
    if !frame.color[i].iter().all(|c| c.is_finite()) || !t.is_finite() {
        r.failures.push(issue(IssueKind::NonFinite, None, f64::NAN));
        return;
    }
    match (frame.outcome[i], o.hit) {
        (Outcome::Hit, hit) => {
            let p = eye + o.dir * t;
            let eps = oracle.stop_epsilon(t, p, tol.machine_epsilon);
            let after = 2.0 * eps + hit.map_or(0.0, |h| h.bracket);
            if let Some(h) = hit.filter(|h| t > h.t + after) {
                r.failures
                    .push(issue(IssueKind::Overshoot, Some(t), t - h.t));
                return;
            }
            let radius = oracle.stop_radius(t, p, tol);
            let band = hit.map_or(0.0, |h| radius / (-h.slope).max(SLOPE_FLOOR));
            let agrees = hit.is_some_and(|h| t >= h.t - band);
            if !agrees {
                let bound = STOP_SLACK * tol.lipschitz * eps;
                if oracle.field().d(p) <= bound || surface_within(oracle.field(), p, radius) {
                    r.near_miss += 1;
                    r.excused[i] = true;
                } else {
                    r.failures.push(issue(IssueKind::Phantom, Some(t), radius));
                }
                return;
            }
            let h = hit.expect("agreeing hits have an oracle hit");
            r.max_depth_error = r.max_depth_error.max((t - h.t).abs());
            let want = materials.get(frame.material[i] as usize);
            let field = oracle.field();
            if want == Some(field.material(field.eval(p).mat)) {
                r.agree += 1;
            } else if materials_within(field, p, radius)
                .iter()
                .any(|&m| Some(field.material(m)) == want)
            {
                r.material_edge += 1;
                r.excused[i] = true;
            } else {
                r.failures.push(issue(IssueKind::Material, Some(t), 0.0));
            }
        }
        (Outcome::LoopLimit, _) => {
            r.excused[i] = true;
            r.out_of_steps.push(issue(IssueKind::LoopLimit, None, 0.0));
        }
        (_, None) => r.agree += 1,
        (Outcome::MaxSteps, Some(_)) => {
            r.excused[i] = true;
            r.out_of_steps.push(issue(IssueKind::OutOfSteps, None, 0.0));
        }
        (Outcome::Far, Some(h)) => {
            let radius = oracle.stop_radius(h.t, h.point, tol);
            if h.t >= far - radius / (-h.slope).max(SLOPE_FLOOR) {
                r.agree += 1;
            } else {
                r.failures.push(issue(IssueKind::Missed, None, far - h.t));
            }
        }
    }
}
