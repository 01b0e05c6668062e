//! The `oracle` side: the independent f64 oracle's picture of the scene ([`crate::oracle`]),
//! and a side judged against it.
//!
//! A diff of colours against the oracle would count, as differences, what every sphere tracer
//! does by design: stopping up to its hit epsilon before the surface (so at a silhouette or a
//! grazing floor it may hit a little sooner or later, and on a checker take the other cell's
//! colour), and sampling soft shadows only at its march's steps. So a pair with the oracle is
//! judged pixel by pixel, as the test suite judges frames ([`crate::oracle::check`]):
//!
//! - **wrong** (geometry): the oracle's verdicts *phantom*, *overshoot*, *missed*, *material*
//!   and *non-finite*: a hit where no solid lies within the side's stop radius, behind the first
//!   surface, a miss of a surface, a material found nowhere near, a NaN;
//! - **excused**: where the oracle cannot tell a right render from a wrong one — *near misses*
//!   (the side stopped within its tolerance of a solid the ray does not reach first), *material
//!   edges* (a material boundary within its stop radius), rays *out of steps* or cut by a
//!   driver's loop limit, surfaces at the far plane — reported, not compared;
//! - every other pixel is compared in **colour** within the tolerance: first against the
//!   oracle's colour of its own surface point; beyond the tolerance, against the oracle's colour
//!   of the side's own stop point (its normal by central differences of the side's normal
//!   offset, as `tests/oracle.rs` checks the shading); and where the scene has soft shadows and
//!   the colour still differs, against the range the model allows any shadow sampling (each
//!   shadowed light from none to all of its light: the renderers sample the shadow ray only at
//!   their steps, the oracle densely). What is beyond all three is a colour difference.
//!
//! Tolerances are those of the side's precision (its machine epsilon) and the scene's Lipschitz
//! bound, as in the test suite; the side's builtins are not known to the oracle, so a driver
//! whose sin/cos err by thousands of ULPs shows as wrong pixels where that moves a surface by
//! more than f32 rounding would.

use std::sync::Arc;

use glam::DVec3;
use serde::Serialize;

use crate::frame::{Frame, NO_MATERIAL, Outcome};
use crate::oracle::check::{self, IssueKind, Tolerance};
use crate::oracle::{Oracle, OracleImage, shade, trace};
use crate::precision::Precision;
use crate::report::common::schema::Device;
use crate::scene::{Material, Scene};

use super::*;

/// The oracle's render of a scene, kept to judge the other sides.
#[derive(Debug)]
pub struct OracleRender {
    /// The oracle.
    pub oracle: Oracle,
    /// Its image (shaded).
    pub image: OracleImage,
}

impl OracleRender {
    /// The oracle of a (valid) scene and its shaded image at `width × height`, to judge frames
    /// of that size with ([`judge`]).
    pub fn new(scene: &Scene, width: u32, height: u32) -> crate::oracle::Result<OracleRender> {
        let oracle = Oracle::new(scene)?;
        let image = oracle.render(width, height, true);
        Ok(OracleRender { oracle, image })
    }
}

/// A side's frame judged by the oracle (see the module documentation). Counts are pixels.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct OracleVerdict {
    /// The side judged (1-based).
    pub side: usize,
    /// Pixels judged.
    pub pixels: usize,
    /// Geometry and colour agree (within the tolerance, at the oracle's or the side's point).
    pub agree: usize,
    /// Of `agree`: the colour agrees only at the side's own stop point.
    pub agree_at_own_point: usize,
    /// Of `agree`: the colour is within the range soft shadows allow, not at the oracle's.
    pub agree_within_shadow_range: usize,
    /// Wrong geometry: phantom hits.
    pub phantom: usize,
    /// Wrong geometry: hits behind the first surface.
    pub overshoot: usize,
    /// Wrong geometry: missed surfaces.
    pub missed: usize,
    /// Wrong material (none of those around the hit point).
    pub material: usize,
    /// Non-finite colour or depth.
    pub non_finite: usize,
    /// Excused: near misses.
    pub near_miss: usize,
    /// Excused: material edges.
    pub material_edge: usize,
    /// Excused: rays out of steps, or cut short by the driver's loop limit.
    pub out_of_steps: usize,
    /// Excused: the surface is at the far plane and the side missed it.
    pub far_plane: usize,
    /// Geometry agrees, colour beyond the tolerance of all three references.
    pub colour_differ: usize,
    /// Largest colour difference (linear RGB channel) among the compared pixels.
    pub max_colour_diff: f64,
    /// RMSE of the colour over the compared pixels (against the closest of the references).
    pub rmse: f64,
    /// Largest depth error where the geometry agrees.
    pub max_depth_error: f64,
    /// The first wrong pixels (up to 8): `(x, y) kind, side t, oracle t`.
    pub examples: Vec<String>,
}

impl OracleVerdict {
    /// Wrong pixels (geometry, material, non-finite).
    pub fn wrong(&self) -> usize {
        self.phantom + self.overshoot + self.missed + self.material + self.non_finite
    }
    /// Excused pixels (not compared).
    pub fn excused(&self) -> usize {
        self.near_miss + self.material_edge + self.out_of_steps + self.far_plane
    }
    /// One line for the table.
    pub fn line(&self) -> String {
        format!(
            "{} agree ({} at its own stop point, {} within the soft-shadow range); wrong: {} \
             ({} phantom, {} overshoot, {} missed, {} material, {} non-finite); excused, not \
             compared: {} ({} near misses, {} material edges, {} out of steps, {} at the far \
             plane); colour beyond the tolerance: {} (max {:.2e}, RMSE {:.2e}); depth error \
             where they agree ≤ {:.2e}",
            self.agree,
            self.agree_at_own_point,
            self.agree_within_shadow_range,
            self.wrong(),
            self.phantom,
            self.overshoot,
            self.missed,
            self.material,
            self.non_finite,
            self.excused(),
            self.near_miss,
            self.material_edge,
            self.out_of_steps,
            self.far_plane,
            self.colour_differ,
            self.max_colour_diff,
            self.rmse,
            self.max_depth_error
        )
    }
}

/// Renders the oracle's side: its shaded image as a frame whose material ids are the scene's
/// (those the renderers write), with the oracle kept for judging.
pub(super) fn render_oracle(
    side: &Side,
    scene: &Scene,
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let start = std::time::Instant::now();
    let oracle = Oracle::new(scene).map_err(|e| e.to_string())?;
    let image = oracle.render(settings.width, settings.height, true);
    let mut frame = image.to_frame();
    let materials = scene.analyse().materials.materials;
    for m in frame.material.iter_mut().filter(|m| **m != NO_MATERIAL) {
        let want = oracle.material(*m);
        *m = materials
            .iter()
            .position(|x| x == want)
            .map_or(NO_MATERIAL, |k| k as u32);
    }
    let mut r = SideRender::from_frame(0, &side.label, frame);
    let i = &mut r.info;
    i.spec = side.spec.clone();
    i.backend = "oracle".into();
    i.precision = Precision::F64;
    i.device = Device {
        name: crate::report::common::machine::cpu_model().unwrap_or_else(|| "host CPU".into()),
        device_type: "oracle".into(),
        driver_name: "sdfmarch oracle".into(),
        driver_info: "f64, first surfaces from the field's sign".into(),
        driver_version: env!("CARGO_PKG_VERSION").into(),
        ..Device::default()
    };
    i.wall_s = start.elapsed().as_secs_f64();
    r.oracle = Some(Arc::new(OracleRender { oracle, image }));
    Ok(r)
}

/// What a pixel's colour is compared with, and how it fared.
enum Colour {
    /// Within the tolerance of the oracle's colour of its own point.
    Agree,
    /// Within the tolerance only at the side's own stop point.
    OwnPoint,
    /// Within the range soft shadows allow.
    ShadowRange,
    /// Beyond all of them.
    Differ,
}

fn rgb(c: [f32; 4]) -> DVec3 {
    DVec3::new(c[0].into(), c[1].into(), c[2].into())
}

/// The scenes the shadow range is shaded with: no shadows (each light fully on), no lights.
fn shadow_bounds(scene: &Scene) -> Option<(Scene, Scene)> {
    scene.settings.shadows.as_ref()?;
    let mut lit = scene.clone();
    lit.settings.shadows = None;
    let mut dark = lit.clone();
    dark.lights.clear();
    Some((lit, dark))
}

/// The colour of an agreeing hit at pixel `i` against the oracle (see the module docs).
fn hit_colour(
    o: &OracleRender,
    bounds: &Option<(Scene, Scene)>,
    frame: &Frame,
    i: usize,
    dir: DVec3,
    reference: DVec3,
    tolerance: f64,
) -> (Colour, f64) {
    let c = rgb(frame.color[i]);
    let d0 = (c - reference).abs().max_element();
    if d0 <= tolerance {
        return (Colour::Agree, d0);
    }
    let scene = o.oracle.scene();
    let t = f64::from(frame.depth[i]);
    let p = scene.camera.eye + dir * t;
    let st = &scene.settings;
    let e = st
        .normal_epsilon
        .max(st.hit_epsilon_floor.max(st.hit_epsilon * t));
    let g = trace::gradient(o.oracle.field(), p, e);
    let n = if g.length() > 1e-12 {
        g.normalize()
    } else {
        -dir
    };
    let (field, spacing) = (o.oracle.field(), o.oracle.spacing());
    let mat = field.eval(p).mat;
    let own = shade::surface(scene, field, spacing, p, n, dir, mat, t);
    let d1 = (c - own).abs().max_element();
    if d1 <= tolerance {
        return (Colour::OwnPoint, d1);
    }
    if let Some((lit, dark)) = bounds {
        let hi = shade::surface(lit, field, spacing, p, n, dir, mat, t);
        let lo = shade::surface(dark, field, spacing, p, n, dir, mat, t);
        let (lo, hi) = (lo.min(hi), lo.max(hi));
        let inside = (0..3).all(|k| c[k] >= lo[k] - tolerance && c[k] <= hi[k] + tolerance);
        if inside && (hi - own).abs().max_element() > tolerance {
            return (Colour::ShadowRange, 0.0);
        }
    }
    (Colour::Differ, d0.min(d1))
}

/// The frame of side `side` (precision `precision`) judged by the oracle; `materials` are the
/// scene's (the frame's ids).
pub fn judge(
    o: &OracleRender,
    side: usize,
    frame: &Frame,
    precision: Precision,
    materials: &[Material],
    tolerance: f32,
) -> OracleVerdict {
    let scene = o.oracle.scene();
    let tol = Tolerance::of(
        scene,
        match precision {
            Precision::F32 => f64::from(f32::EPSILON),
            Precision::F64 => f64::EPSILON,
        },
    );
    let r = check::against(&o.oracle, &o.image, frame, materials, &tol);
    let mut v = OracleVerdict {
        side,
        pixels: r.pixels,
        near_miss: r.near_miss,
        material_edge: r.material_edge,
        out_of_steps: r.out_of_steps.len(),
        max_depth_error: r.max_depth_error,
        ..OracleVerdict::default()
    };
    let mut wrong = vec![false; frame.len()];
    for f in &r.failures {
        wrong[frame.index(f.x, f.y)] = true;
        match f.kind {
            IssueKind::Phantom => v.phantom += 1,
            IssueKind::Overshoot => v.overshoot += 1,
            IssueKind::Missed => v.missed += 1,
            IssueKind::Material => v.material += 1,
            _ => v.non_finite += 1,
        }
        if v.examples.len() < 8 {
            let t = |x: Option<f64>| x.map_or("-".into(), |x| format!("{x:.5}"));
            v.examples.push(format!(
                "({}, {}) {:?}: side t {}, oracle t {}",
                f.x,
                f.y,
                f.kind,
                t(f.renderer_t),
                t(f.oracle_t)
            ));
        }
    }
    let bounds = shadow_bounds(scene);
    let tolerance = f64::from(tolerance);
    let mut sum_sq = 0.0;
    let mut compared = 0usize;
    for y in 0..frame.height {
        for x in 0..frame.width {
            let i = frame.index(x, y);
            if wrong[i] || r.excused[i] {
                continue;
            }
            let px = o.image.at(x, y);
            let reference = px.rgb.unwrap_or(DVec3::ZERO);
            if frame.outcome[i] != Outcome::Hit && px.hit.is_some() {
                v.far_plane += 1;
                continue;
            }
            let (verdict, d) = if frame.outcome[i] == Outcome::Hit {
                hit_colour(o, &bounds, frame, i, px.dir, reference, tolerance)
            } else {
                let d = (rgb(frame.color[i]) - reference).abs().max_element();
                if d <= tolerance {
                    (Colour::Agree, d)
                } else {
                    (Colour::Differ, d)
                }
            };
            compared += 1;
            sum_sq += d * d;
            v.max_colour_diff = v.max_colour_diff.max(d);
            match verdict {
                Colour::Agree => v.agree += 1,
                Colour::OwnPoint => {
                    v.agree += 1;
                    v.agree_at_own_point += 1;
                }
                Colour::ShadowRange => {
                    v.agree += 1;
                    v.agree_within_shadow_range += 1;
                }
                Colour::Differ => v.colour_differ += 1,
            }
        }
    }
    v.rmse = (sum_sq / compared.max(1) as f64).sqrt();
    v
}

/// The oracle verdict of a pair, when one side (and only one) is the oracle: the other side
/// judged.
pub(super) fn pair_verdict(
    a: &SideRender,
    b: &SideRender,
    tolerance: f32,
) -> Option<OracleVerdict> {
    let (o, other) = match (&a.oracle, &b.oracle) {
        (Some(o), None) => (o, b),
        (None, Some(o)) => (o, a),
        _ => return None,
    };
    let materials = o.oracle.scene().analyse().materials.materials;
    Some(judge(
        o,
        other.info.index,
        &other.frame,
        other.info.precision,
        &materials,
        tolerance,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The seed at 48×36: the oracle, the CPU reference in f64, and that frame with one phantom
    /// hit, one colour changed and one ray out of steps put in.
    #[test]
    fn a_side_is_judged_by_the_oracle_wrong_excused_and_colour_apart() {
        let scene = Scene::seed();
        let s = CompareSettings {
            width: 48,
            height: 36,
            precision: Precision::F64,
            ..CompareSettings::default()
        };
        let oracle: Side = "oracle".parse().unwrap();
        let cpu: Side = "cpu:f64".parse().unwrap();
        let mut renders = vec![
            render_here(1, &oracle, &scene, &s).unwrap(),
            render_here(2, &cpu, &scene, &s).unwrap(),
        ];
        for (k, r) in renders.iter_mut().enumerate() {
            r.info.index = k + 1;
        }
        let mut broken = SideRender::from_frame(3, "broken", renders[1].frame.clone());
        broken.info.precision = Precision::F64;
        let o = renders[0].oracle.clone().unwrap();
        let f = &mut broken.frame;
        let image = &o.image;
        let miss = (0..f.len())
            .find(|&i| f.outcome[i] == Outcome::Far && image.pixels[i].hit.is_none())
            .expect("the seed's sky");
        f.outcome[miss] = Outcome::Hit;
        f.depth[miss] = 1.0;
        f.material[miss] = 0;
        let materials = scene.analyse().materials.materials;
        let base = judge(&o, 2, &renders[1].frame, Precision::F64, &materials, 2e-4);
        assert!(
            base.pixels == 48 * 36 && base.wrong() == 0,
            "{}",
            base.line()
        );
        // An interior hit pixel, well inside a surface, whose colour agrees: made 0.1 redder.
        let (w, h) = (48, 36);
        let inner = (w + 1..w * (h - 1) - 1)
            .find(|&i| {
                [i, i - 1, i + 1, i - w, i + w]
                    .iter()
                    .all(|&j| f.outcome[j] == Outcome::Hit && image.pixels[j].hit.is_some())
                    && (rgb(f.color[i]) - image.pixels[i].rgb.unwrap())
                        .abs()
                        .max_element()
                        < 1e-6
            })
            .expect("an agreeing surface pixel");
        f.color[inner][0] += 0.1;
        let cut = (0..f.len())
            .rev()
            .find(|&i| f.outcome[i] == Outcome::Hit && i != inner && image.pixels[i].hit.is_some())
            .unwrap();
        f.outcome[cut] = Outcome::MaxSteps;
        renders.push(broken);
        let mut t = Thresholds::default();
        t.add("--max-flips", "0", &set_flips).unwrap();
        let r = build_report(
            "seed",
            &scene,
            &s,
            2e-4,
            t,
            &PairChoice::Reference(1),
            &renders,
        )
        .unwrap();
        let (good, bad) = (
            r.pairs[0].oracle.as_ref().unwrap(),
            r.pairs[1].oracle.as_ref().unwrap(),
        );
        assert_eq!((good.side, bad.side), (2, 3));
        assert_eq!(bad.phantom, good.phantom + 1, "{}", bad.line());
        assert_eq!(bad.wrong(), good.wrong() + 1, "{}", bad.line());
        assert_eq!(bad.colour_differ, good.colour_differ + 1, "{}", bad.line());
        assert_eq!(bad.out_of_steps, good.out_of_steps + 1, "{}", bad.line());
        assert!(r.pairs[0].pass && !r.pairs[1].pass);
        assert!(
            r.pairs[1].failures[0].contains("judged by the oracle: 1 wrong pixels"),
            "{:?}",
            r.pairs[1].failures
        );
        let order: Vec<&str> = r.ranking.iter().map(|e| e.label.as_str()).collect();
        assert_eq!(order, ["cpu:f64", "broken"]);
        assert_eq!(r.ranking[1].excused, Some(bad.excused()));
        let text = table(&r);
        assert!(
            text.contains("side 3 judged by the oracle") && text.contains("excused"),
            "{text}"
        );
        assert!(r.warnings.is_empty(), "{:?}", r.warnings);
        assert!("env:A=1:oracle".parse::<Side>().is_err());
    }
}
