//! `compare --explain`: why two sides differ. Each differing pair is rendered again with the
//! kernel's own software builtins in place of the drivers' ([`SoftBuiltins`]: sin/cos, pow, and
//! both), and the pair diffed again; the share of its interior differences (and flips, and RMSE)
//! that vanishes is what the swapped builtins account for. Every conformant driver computes the
//! software builtins alike (they use only correctly rounded +, −, × and ÷), so what remains is
//! due to something else. The swaps tried are those the scene's kernel has (a kernel without
//! trigonometry has no sin/cos to swap); each Vulkan side's probe of those builtins is recorded
//! beside, so the table shows which driver's builtin is the less precise.

use serde::Serialize;

use crate::render::SoftBuiltins;
use crate::scene::Scene;

use super::*;

/// A pair diffed again with some builtins in software.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SwapResult {
    /// The builtins swapped (`sin/cos`, `pow`, `sin/cos + pow`).
    pub swap: String,
    /// Interior pixels beyond the tolerance.
    pub interior_differ: usize,
    /// Flips.
    pub flips: usize,
    /// RMSE.
    pub rmse: f64,
    /// Largest interior difference.
    pub max_abs_interior: f32,
    /// Share of the pair's interior differences that vanished, in percent (100 when there
    /// were none to begin with).
    pub interior_vanished: f64,
    /// Share of its flips that vanished, in percent.
    pub flips_vanished: f64,
    /// Share of its RMSE that vanished, in percent.
    pub rmse_vanished: f64,
}

/// What `--explain` found for one pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Explanation {
    /// Side A.
    pub a: usize,
    /// Side B.
    pub b: usize,
    /// Labels of A and B.
    pub labels: (String, String),
    /// The pair as compared (its own builtins).
    pub interior_differ: usize,
    /// Its flips.
    pub flips: usize,
    /// Its RMSE.
    pub rmse: f64,
    /// The swaps tried, in order.
    pub swaps: Vec<SwapResult>,
    /// The sides rendered again (the others, CPU and file sides, keep their frames).
    pub rerendered: Vec<usize>,
    /// The conclusion in one sentence.
    pub summary: String,
}

fn percent_gone(before: f64, after: f64) -> f64 {
    if before <= 0.0 {
        100.0
    } else {
        (100.0 * (1.0 - after / before)).clamp(-1e6, 100.0)
    }
}

/// The swaps a scene's f32 kernel can make: sin/cos when it has trigonometry, pow when it has a
/// specular term, both when it has both.
pub fn swaps_for(scene: &Scene, settings: &CompareSettings) -> Vec<SoftBuiltins> {
    let uses = crate::render::builtin_uses(scene);
    let mut out = Vec::new();
    if uses.sin_cos {
        out.push(SoftBuiltins {
            sin_cos: true,
            pow: false,
        });
    }
    if uses.pow {
        out.push(SoftBuiltins {
            sin_cos: false,
            pow: true,
        });
    }
    if uses.sin_cos && uses.pow {
        out.push(SoftBuiltins::ALL);
    }
    if settings.precision != crate::precision::Precision::F32 {
        out.clear();
    }
    out
}

/// Whether a side can be rendered again (a Vulkan side; not the CPU or a saved frame).
fn rerenderable(side: &Side) -> bool {
    matches!(side.target, Target::Vulkan { .. })
}

/// A share in percent for a sentence: whole numbers, one decimal near 0 and 100.
pub fn share(p: f64) -> String {
    let p = p.max(0.0);
    if p == 0.0 || p == 100.0 || (1.0..=99.0).contains(&p) {
        format!("{p:.0}")
    } else {
        format!("{p:.1}")
    }
}

/// The sentence of an explanation: the swap that removes the most interior differences.
fn summarise(e: &Explanation) -> String {
    let (a, b) = (&e.labels.0, &e.labels.1);
    if e.interior_differ + e.flips == 0 {
        return format!("{a} vs {b}: nothing to explain, the pair agrees");
    }
    // The swap that removes the most; on a tie the first (the fewest builtins swapped).
    let best = e
        .swaps
        .iter()
        .fold(None::<&SwapResult>, |best, w| match best {
            Some(b) if b.interior_vanished >= w.interior_vanished => Some(b),
            _ => Some(w),
        });
    match best {
        None => format!(
            "{a} vs {b}: no builtin to swap (the kernel has no sin, cos or pow in f32, or no \
             side renders on Vulkan)"
        ),
        Some(best) => {
            let flips = if e.flips > 0 {
                format!(
                    " and {} % of the flips ({} of {})",
                    share(best.flips_vanished),
                    e.flips - best.flips.min(e.flips),
                    e.flips
                )
            } else {
                String::new()
            };
            format!(
                "{a} vs {b}: {} % of the interior differences ({} of {}){flips} vanish with \
                 software {}",
                share(best.interior_vanished),
                e.interior_differ - best.interior_differ.min(e.interior_differ),
                e.interior_differ,
                best.swap
            )
        }
    }
}

/// A pair's interior differences, flips and RMSE as the table counts them: against the oracle,
/// its colour differences, wrong pixels and RMSE over the pixels it compares.
fn counts(p: &PairReport) -> (usize, usize, f64) {
    match &p.oracle {
        Some(v) => (v.colour_differ, v.wrong(), v.rmse),
        None => (p.stats.interior_differ, p.stats.flips, p.stats.rmse),
    }
}

/// [`counts`] (and the largest interior difference) of frames `fa` and `fb` of sides `a` and
/// `b`: judged by the oracle when one side is the oracle.
fn distance(
    renders: &[SideRender],
    (a, fa): (usize, &crate::frame::Frame),
    (b, fb): (usize, &crate::frame::Frame),
    tolerance: f32,
) -> Result<(usize, usize, f64, f32)> {
    let judged = match (&renders[a - 1].oracle, &renders[b - 1].oracle) {
        (Some(o), None) => Some((o, b, fb)),
        (None, Some(o)) => Some((o, a, fa)),
        _ => None,
    };
    if let Some((o, i, f)) = judged {
        let materials = o.oracle.scene().analyse().materials.materials;
        let v = judge(
            o,
            i,
            f,
            renders[i - 1].info.precision,
            &materials,
            tolerance,
        );
        return Ok((v.colour_differ, v.wrong(), v.rmse, v.max_colour_diff as f32));
    }
    let d = crate::frame::diff::diff(fa, fb, tolerance).map_err(|source| CompareError::Diff {
        a,
        b,
        source,
    })?;
    Ok((d.interior_differ, d.flips, d.rmse, d.max_abs_interior))
}

/// Explains every compared pair that differs (see the module documentation): renders the
/// Vulkan sides again with each swap, diffs the pairs again, and records each Vulkan side's
/// probe of the swapped builtins. `progress` hears of each render.
pub fn explain(
    report: &mut CompareReport,
    renders: &mut [SideRender],
    sides: &[Side],
    scene: &Scene,
    settings: &CompareSettings,
    progress: &mut dyn FnMut(&str),
) -> Result<()> {
    let swaps = swaps_for(scene, settings);
    let differing: Vec<(usize, usize)> = report
        .pairs
        .iter()
        .filter(|p| counts(p).0 + counts(p).1 > 0)
        .map(|p| (p.a, p.b))
        .collect();
    let mut needed: Vec<usize> = differing
        .iter()
        .flat_map(|&(a, b)| [a, b])
        .filter(|&i| rerenderable(&sides[i - 1]))
        .collect();
    needed.sort_unstable();
    needed.dedup();
    // Each needed side once per swap, plus its probe of the builtins.
    let mut again: Vec<(usize, SoftBuiltins, crate::frame::Frame)> = Vec::new();
    for &i in &needed {
        for &swap in &swaps {
            progress(&format!(
                "explain: side {i} '{}' with software {}",
                sides[i - 1].label,
                swap.name()
            ));
            let s = CompareSettings {
                soft_builtins: swap,
                ..settings.clone()
            };
            let r = render_side(i, &sides[i - 1], scene, &s)?;
            again.push((i, swap, r.frame));
        }
        progress(&format!("explain: probing side {i}'s builtins"));
        let probe = probe_side(i, &sides[i - 1], settings)?;
        renders[i - 1].info.builtins = probe.clone();
        report.sides[i - 1].builtins = probe;
    }
    let frame_of = |i: usize, swap: SoftBuiltins| -> &crate::frame::Frame {
        again
            .iter()
            .find(|(j, s, _)| *j == i && *s == swap)
            .map(|(_, _, f)| f)
            .unwrap_or(&renders[i - 1].frame)
    };
    let mut out = Vec::new();
    for &(a, b) in &differing {
        let p = report
            .pairs
            .iter()
            .find(|p| (p.a, p.b) == (a, b))
            .expect("a compared pair");
        let mut e = Explanation {
            a,
            b,
            labels: (p.a_label.clone(), p.b_label.clone()),
            interior_differ: counts(p).0,
            flips: counts(p).1,
            rmse: counts(p).2,
            swaps: Vec::new(),
            rerendered: [a, b].into_iter().filter(|i| needed.contains(i)).collect(),
            summary: String::new(),
        };
        if !e.rerendered.is_empty() {
            for &swap in &swaps {
                let (fa, fb) = (frame_of(a, swap), frame_of(b, swap));
                let d = distance(renders, (a, fa), (b, fb), report.tolerance)?;
                e.swaps.push(SwapResult {
                    swap: swap.name().to_string(),
                    interior_differ: d.0,
                    flips: d.1,
                    rmse: d.2,
                    max_abs_interior: d.3,
                    interior_vanished: percent_gone(e.interior_differ as f64, d.0 as f64),
                    flips_vanished: percent_gone(e.flips as f64, d.1 as f64),
                    rmse_vanished: percent_gone(e.rmse, d.2),
                });
            }
        }
        e.summary = summarise(&e);
        out.push(e);
    }
    report.explanations = out;
    Ok(())
}
