//! Diffing the chosen pairs of rendered sides: each pair's metrics and thresholds, the heat
//! scale, the ranking by distance to a referee, and the warnings about the sides.

use crate::frame::diff;
use crate::frame::{Frame, Outcome};
use crate::scene::Scene;

use super::*;

/// The percentile of the differing interior pixels that sets a heat map's default scale.
pub const HEAT_PERCENTILE: f64 = 99.0;

/// The largest channel difference of every interior pixel (same hit/miss state and material)
/// that differs at all, sorted.
fn interior_differences(a: &Frame, b: &Frame) -> Vec<f32> {
    let class = |f: &Frame, i: usize| (f.outcome[i] == Outcome::Hit).then_some(f.material[i]);
    let mut v: Vec<f32> = (0..a.len().min(b.len()))
        .filter(|&i| class(a, i) == class(b, i))
        .map(|i| {
            (0..3)
                .map(|k| (a.color[i][k] - b.color[i][k]).abs())
                .fold(
                    0.0f32,
                    |m, d| if d.is_nan() { f32::INFINITY } else { m.max(d) },
                )
        })
        .filter(|&m| m > 0.0)
        .collect();
    v.sort_by(f32::total_cmp);
    v
}

/// The default heat scale of a pair and its rule: the [`HEAT_PERCENTILE`]th percentile of the
/// differing interior pixels' largest channel difference (so one outlier, a swapped checker
/// cell, does not turn the rest black), at least 1e-7; `none` when no interior pixel differs.
pub fn heat_scale(a: &Frame, b: &Frame) -> (f32, String) {
    let v = interior_differences(a, b);
    if v.is_empty() {
        return (1e-7, "none".into());
    }
    let k = ((HEAT_PERCENTILE / 100.0 * v.len() as f64).ceil() as usize).clamp(1, v.len());
    let p = v[k - 1];
    let p = if p.is_finite() { p.max(1e-7) } else { 1.0 };
    (p, format!("p{HEAT_PERCENTILE:.0}"))
}

/// Compares side B against side A with an interior tolerance and checks the pair's limits.
pub fn pair_report(
    a: &SideRender,
    b: &SideRender,
    tolerance: f32,
    limits: &Limits,
) -> Result<PairReport> {
    let stats = diff::diff(&a.frame, &b.frame, tolerance).map_err(|source| CompareError::Diff {
        a: a.info.index,
        b: b.info.index,
        source,
    })?;
    let mut failures = Vec::new();
    // Pixels a side could not compute are no measurement of it, whatever the thresholds.
    for side in [a, b] {
        let cut = side.frame.loop_limited();
        if cut > 0 {
            failures.push(format!(
                "side {} '{}' did not compute {cut} pixels: {} ended the kernel's loops early \
                 (its loop limit; outcome 'loop limit' in the frame)",
                side.info.index, side.info.label, side.info.device.name
            ));
        }
    }
    if let Some(max) = limits.max_rmse
        && (stats.rmse.is_nan() || stats.rmse > max)
    {
        failures.push(format!("RMSE {:.3e} > --max-rmse {max:.3e}", stats.rmse));
    }
    let oracle = oracle::pair_verdict(a, b, tolerance);
    // Against the oracle, the interior count is its colour differences and the flips its wrong
    // pixels; the pixels it excuses count in neither.
    let (interior, flips, what) = match &oracle {
        Some(v) => (v.colour_differ, v.wrong(), "judged by the oracle: "),
        None => (stats.interior_differ, stats.flips, ""),
    };
    if let Some(max) = limits.max_interior_pixels
        && interior > max
    {
        failures.push(format!(
            "{what}{interior} interior pixels beyond the tolerance {tolerance:.1e} > \
             --max-interior-pixels {max}"
        ));
    }
    if let Some(max) = limits.max_flips
        && flips > max
    {
        let kind = if oracle.is_some() {
            "wrong pixels (geometry or material)"
        } else {
            "flips (hit/miss or material)"
        };
        failures.push(format!("{what}{flips} {kind} > --max-flips {max}"));
    }
    let (heat_scale, heat_scale_rule) = heat_scale(&a.frame, &b.frame);
    Ok(PairReport {
        a: a.info.index,
        b: b.info.index,
        a_label: a.info.label.clone(),
        b_label: b.info.label.clone(),
        percent: PairPercent {
            agree: stats.percent(stats.agree),
            interior_differ: stats.percent(stats.interior_differ),
            flips: stats.percent(stats.flips),
        },
        heat_scale,
        heat_scale_rule,
        limits: *limits,
        stats,
        oracle,
        heat_map: None,
        pass: failures.is_empty(),
        failures,
    })
}

/// Warnings about sides that are the same driver: two Vulkan sides (or saved frames) with the
/// same device UUID, driver information and version, or two CPU sides in the same precision.
pub fn same_driver_warnings(sides: &[SideInfo]) -> Vec<String> {
    let mut out = Vec::new();
    for (i, a) in sides.iter().enumerate() {
        for b in &sides[i + 1..] {
            let (da, db) = (&a.device, &b.device);
            let same = if da.device_uuid.is_empty() || db.device_uuid.is_empty() {
                (da.device_type == "host" && db.device_type == "host" && a.precision == b.precision)
                    || (da.device_type == "oracle" && db.device_type == "oracle")
            } else {
                (&da.device_uuid, &da.driver_info, &da.driver_version)
                    == (&db.device_uuid, &db.driver_info, &db.driver_version)
            };
            if !same {
                continue;
            }
            let env = if a.env == b.env {
                String::new()
            } else {
                let manifest = |k: &String| k == "VK_DRIVER_FILES" || k == "VK_ICD_FILENAMES";
                let words = |s: &SideInfo, loader: bool| {
                    let v: Vec<String> = s
                        .env
                        .iter()
                        .filter(|(k, _)| manifest(k) == loader)
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect();
                    match (v.is_empty(), loader) {
                        (true, false) => "none".to_string(),
                        (true, true) => "the system's".to_string(),
                        (false, _) => v.join(" "),
                    }
                };
                // Two manifests of one driver (a copy, a bare library name) differ only there.
                let loader = words(a, false) == words(b, false);
                format!(
                    "; only their {} differ ({} against {})",
                    if loader {
                        "driver manifests"
                    } else {
                        "environments"
                    },
                    words(a, loader),
                    words(b, loader)
                )
            };
            out.push(format!(
                "sides {} '{}' and {} '{}' are the same driver: {} (device UUID {}){env}",
                a.index,
                a.label,
                b.index,
                b.label,
                a.description(),
                if da.device_uuid.is_empty() {
                    "-"
                } else {
                    &da.device_uuid
                }
            ));
        }
    }
    out
}

/// With a referee, the other sides from closest to farthest: fewest interior differences plus
/// flips, then smallest RMSE. With the oracle as the referee: fewest wrong pixels plus colour
/// differences, then the smallest RMSE over the pixels it compares (those it excuses count in
/// neither).
pub fn ranking(pairs: &[PairReport], reference: usize) -> Vec<Rank> {
    let mut r: Vec<Rank> = pairs
        .iter()
        .filter(|p| p.a == reference)
        .map(|p| match &p.oracle {
            Some(v) => Rank {
                place: 0,
                index: p.b,
                label: p.b_label.clone(),
                interior_differ: v.colour_differ,
                flips: v.wrong(),
                rmse: v.rmse,
                max_abs_interior: v.max_colour_diff as f32,
                excused: Some(v.excused()),
            },
            None => Rank {
                place: 0,
                index: p.b,
                label: p.b_label.clone(),
                interior_differ: p.stats.interior_differ,
                flips: p.stats.flips,
                rmse: p.stats.rmse,
                max_abs_interior: p.stats.max_abs_interior,
                excused: None,
            },
        })
        .collect();
    r.sort_by(|x, y| {
        (x.interior_differ + x.flips)
            .cmp(&(y.interior_differ + y.flips))
            .then(x.rmse.total_cmp(&y.rmse))
    });
    for (k, e) in r.iter_mut().enumerate() {
        e.place = k + 1;
    }
    r
}

/// Builds the report of rendered sides over the chosen pairs (B against A).
pub fn build_report(
    scene_name: &str,
    scene: &Scene,
    settings: &CompareSettings,
    tolerance: f32,
    thresholds: Thresholds,
    choice: &PairChoice,
    renders: &[SideRender],
) -> Result<CompareReport> {
    if renders.len() < 2 {
        return Err(CompareError::TooFewSides(renders.len()));
    }
    if !(tolerance >= 0.0 && tolerance.is_finite()) {
        return Err(CompareError::Invalid(format!(
            "the tolerance must be a finite number ≥ 0, not {tolerance}"
        )));
    }
    let chosen = choice.pairs(renders.len())?;
    thresholds.check_pairs(&chosen)?;
    let mut pairs = Vec::new();
    for (a, b) in chosen {
        let limits = thresholds.for_pair(a, b);
        pairs.push(pair_report(
            side_of(renders, a),
            side_of(renders, b),
            tolerance,
            &limits,
        )?);
    }
    let sides: Vec<SideInfo> = renders.iter().map(|r| r.info.clone()).collect();
    Ok(CompareReport {
        scene: scene_name.to_string(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        settings: settings.clone(),
        tolerance,
        checked: !thresholds.is_empty(),
        thresholds,
        pair_choice: choice.clone(),
        ranking: choice
            .reference()
            .map(|r| ranking(&pairs, r))
            .unwrap_or_default(),
        warnings: same_driver_warnings(&sides),
        sides,
        pass: pairs.iter().all(|p| p.pass),
        pairs,
        explanations: Vec::new(),
        contact_sheet: None,
        json: None,
    })
}
