//! Every runner's picture judged by the independent oracle ([`crate::oracle`]) at a reduced size,
//! with the compare report's judge ([`crate::report::compare::judge`]): a runner whose picture
//! the oracle calls wrong fails its case, whoever wrote the kernel.

use serde::Serialize;

use crate::frame::Frame;
use crate::precision::Precision;
use crate::report::compare::{OracleRender, OracleVerdict, judge};
use crate::scene::Scene;

use super::*;

/// Width at which the oracle judges the cases of at most [`ORACLE_FULL_PRIMITIVES`] primitives
/// (the seed, 1 and 16 spheres), unless the case is narrower: the oracle samples the field
/// hundreds to thousands of times per ray, so it judges a smaller image than the one timed.
pub const ORACLE_WIDTH: u32 = 128;

/// Up to this many primitives a case is judged at the full [`BenchSpec::oracle_width`]; each
/// 16× more primitives halve the judged width (256 spheres: 64, 4096: 32, 16384: 23 at the
/// default), so the oracle's time (rays × primitives) grows with the square root of the count.
pub const ORACLE_FULL_PRIMITIVES: usize = 16;

/// Colour tolerance of the judging (max abs per linear RGB channel): beyond it, at the oracle's
/// surface point, at the runner's own stop point and outside the soft-shadow range, a pixel's
/// colour is wrong.
pub const ORACLE_TOLERANCE: f32 = 0.02;

/// Largest share of a runner's judged pixels the oracle may call wrong (geometry, material,
/// non-finite, or colour beyond [`ORACLE_TOLERANCE`]), percent: beyond it, or with any pixel
/// the driver did not compute, the runner's picture is wrong and its case fails.
pub const ORACLE_WRONG_PERCENT: f64 = 0.1;

/// The oracle's verdict on a runner's picture.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    /// Every judged pixel agrees, or is excused for a reason other than a near miss.
    Agree,
    /// Right, with near misses (the runner stopped within its tolerance of a surface the ray
    /// does not reach first, as a sphere tracer does at grazed silhouettes): reported, not a
    /// failure.
    Near,
    /// Wrong: more than [`ORACLE_WRONG_PERCENT`] of the pixels wrong, or pixels not computed
    /// (in the judged image or in the timed one).
    Wrong,
}

/// A runner's image judged by the oracle at `width × height`. Counts are pixels.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OracleJudgement {
    /// Width of the judged image.
    pub width: u32,
    /// Height of the judged image.
    pub height: u32,
    /// Pixels judged.
    pub pixels: usize,
    /// Geometry and colour agree.
    pub agree: usize,
    /// Near misses (excused, reported).
    pub near: usize,
    /// Wrong: geometry (phantom hits, overshoots, missed surfaces), material, non-finite, and
    /// colour beyond [`ORACLE_TOLERANCE`].
    pub wrong: usize,
    /// Of `wrong`: colour beyond the tolerance where the geometry agrees.
    pub colour_differ: usize,
    /// Excused for another reason: material edges, rays out of steps, surfaces at the far
    /// plane.
    pub other_excused: usize,
    /// Pixels the driver did not compute (loop limit) in the judged image.
    pub not_computed: usize,
    /// Largest depth error where the geometry agrees.
    pub max_depth_error: f64,
    /// The first wrong pixels, as the compare report writes them.
    pub examples: Vec<String>,
    /// The verdict.
    pub verdict: Verdict,
}

impl OracleJudgement {
    /// The judgement of the oracle's verdict on a frame with `not_computed` pixels cut short.
    pub fn of(v: &OracleVerdict, (width, height): (u32, u32), not_computed: usize) -> Self {
        let wrong = v.wrong() + v.colour_differ;
        let share = 100.0 * wrong as f64 / v.pixels.max(1) as f64;
        let verdict = if not_computed > 0 || share > ORACLE_WRONG_PERCENT {
            Verdict::Wrong
        } else if v.near_miss > 0 {
            Verdict::Near
        } else {
            Verdict::Agree
        };
        OracleJudgement {
            width,
            height,
            pixels: v.pixels,
            agree: v.agree,
            near: v.near_miss,
            wrong,
            colour_differ: v.colour_differ,
            other_excused: v.excused() - v.near_miss,
            not_computed,
            max_depth_error: v.max_depth_error,
            examples: v.examples.clone(),
            verdict,
        }
    }

    /// Share of the judged pixels that are wrong, percent.
    pub fn wrong_percent(&self) -> f64 {
        100.0 * self.wrong as f64 / self.pixels.max(1) as f64
    }

    /// One cell for the table.
    pub fn cell(&self) -> String {
        let what = match self.verdict {
            Verdict::Agree => "agree",
            Verdict::Near => "near",
            Verdict::Wrong => "WRONG",
        };
        let cut = if self.not_computed > 0 {
            format!(", {} not computed", self.not_computed)
        } else {
            String::new()
        };
        format!(
            "{what}: {} agree, {} near, {} wrong ({:.2} %){cut}",
            self.agree,
            self.near,
            self.wrong,
            self.wrong_percent()
        )
    }
}

/// The size at which the oracle judges a `width × height` case of `primitives` primitives:
/// `oracle_width` (halved per 16× primitives beyond [`ORACLE_FULL_PRIMITIVES`]) or the case's
/// width if smaller, the case's aspect ratio kept.
pub fn oracle_size((w, h): (u32, u32), primitives: usize, oracle_width: u32) -> (u32, u32) {
    let shrink = (primitives as f64 / ORACLE_FULL_PRIMITIVES as f64)
        .max(1.0)
        .powf(0.25);
    let jw = ((f64::from(oracle_width) / shrink).round() as u32).clamp(1, w.max(1));
    let jh = ((f64::from(h) * f64::from(jw) / f64::from(w.max(1))).round() as u32).max(1);
    (jw, jh)
}

/// A frame of `scene` rendered in f32 judged by the oracle `o` of the frame's size (the scene's
/// material ids): the compare report's per-pixel verdicts, summed up.
pub fn judge_frame(o: &OracleRender, scene: &Scene, frame: &Frame) -> OracleJudgement {
    let materials = scene.analyse().materials.materials;
    let v = judge(o, 0, frame, Precision::F32, &materials, ORACLE_TOLERANCE);
    OracleJudgement::of(&v, (frame.width, frame.height), frame.loop_limited())
}

/// Every runner of a case rendered once more at the oracle's size (see [`oracle_size`]) and
/// judged; one judgement per runner, in order.
pub(super) fn judge_runners(
    scene: &Scene,
    runners: &[(Runner, run::Prepared)],
    size: (u32, u32),
    progress: &mut dyn FnMut(&str),
    name: &str,
) -> Result<Vec<OracleJudgement>> {
    let (w, h) = size;
    progress(&format!("{name}: the oracle at {w}×{h}"));
    let o = OracleRender::new(scene, w, h).map_err(|e| BenchError::Invalid(e.to_string()))?;
    let mut out = Vec::with_capacity(runners.len());
    for (runner, p) in runners {
        progress(&format!("{name}: {} judged by the oracle", runner.name()));
        let frame = p.render_full(scene, w, h)?.frame;
        out.push(judge_frame(&o, scene, &frame));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::Outcome;
    use crate::render::{Variant, render_cpu_with};

    fn cpu(scene: &Scene, (w, h): (u32, u32), variant: Variant) -> Frame {
        render_cpu_with(scene, w, h, Precision::F32, variant, &|_| {})
            .unwrap()
            .frame
    }

    /// The oracle's verdicts decide: the naive march of 16 spheres stops within epsilon of grazed
    /// silhouettes (near misses: reported, right), the scene-aware one agrees, a frame with
    /// phantom hits put in, or with pixels not computed, is wrong.
    #[test]
    fn a_runner_wrong_by_the_oracle_fails_and_near_misses_do_not() {
        let scene = scaled_scene(16).unwrap();
        let size = oracle_size((512, 384), 16, 64);
        assert_eq!(size, (64, 48));
        let o = OracleRender::new(&scene, size.0, size.1).unwrap();
        let right = judge_frame(&o, &scene, &cpu(&scene, size, Variant::Specialised));
        assert_eq!(
            (right.verdict, right.wrong),
            (Verdict::Agree, 0),
            "{right:?}"
        );
        let naive = cpu(&scene, size, Variant::Naive);
        let near = judge_frame(&o, &scene, &naive);
        assert!(
            near.verdict == Verdict::Near && near.near > 0 && near.wrong == 0,
            "{near:?}"
        );
        // Phantom hits in the sky: a share of wrong pixels beyond the bound.
        let mut broken = naive.clone();
        let sky: Vec<usize> = (0..broken.len())
            .filter(|&i| broken.outcome[i] != Outcome::Hit && o.image.pixels[i].hit.is_none())
            .take(8)
            .collect();
        assert_eq!(sky.len(), 8);
        for &i in &sky {
            broken.outcome[i] = Outcome::Hit;
            broken.depth[i] = 1.0;
            broken.material[i] = 0;
        }
        let wrong = judge_frame(&o, &scene, &broken);
        assert!(
            wrong.verdict == Verdict::Wrong && wrong.wrong >= 8 && wrong.wrong_percent() > 0.1,
            "{wrong:?}"
        );
        assert!(wrong.cell().starts_with("WRONG"), "{}", wrong.cell());
        // One pixel the driver did not compute is enough.
        let mut cut = naive;
        let hit = (0..cut.len())
            .find(|&i| cut.outcome[i] == Outcome::Hit)
            .unwrap();
        cut.outcome[hit] = Outcome::LoopLimit;
        let cut = judge_frame(&o, &scene, &cut);
        assert_eq!((cut.verdict, cut.not_computed), (Verdict::Wrong, 1));
    }

    #[test]
    fn the_oracle_judges_large_scenes_smaller() {
        assert_eq!(oracle_size((1024, 768), 5, 128), (128, 96));
        assert_eq!(oracle_size((512, 384), 256, 128), (64, 48));
        assert_eq!(oracle_size((512, 384), 4096, 128), (32, 24));
        assert_eq!(oracle_size((16, 12), 1, 128), (16, 12));
        assert_eq!(oracle_size((8, 8), 4096, 128), (8, 8));
    }
}
