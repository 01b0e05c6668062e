//! The comparison's outputs: heat maps, the contact sheet, compare.json and the table.

use std::path::Path;

use image::RgbImage;
#[cfg(feature = "plots")]
use image::{ImageBuffer, Rgb};

use crate::frame::diff;
use crate::report::common::table::{columns, pct, sci};

use super::*;

/// The difference heat map of a pair ([`diff::difference_image`]: black equal, the heat ramp up
/// to the pair's `heat_scale`, magenta flips).
pub fn heat_map(pair: &PairReport, renders: &[SideRender]) -> Result<RgbImage> {
    let (a, b) = (side_of(renders, pair.a), side_of(renders, pair.b));
    diff::difference_image(&a.frame, &b.frame, pair.heat_scale).map_err(|source| {
        CompareError::Diff {
            a: pair.a,
            b: pair.b,
            source,
        }
    })
}

/// The file name of a pair's heat map: `diff-1-2.png`.
pub fn heat_map_name(pair: &PairReport) -> String {
    format!("diff-{}-{}.png", pair.a, pair.b)
}

pub(super) fn save_png(img: &RgbImage, path: &Path) -> Result<()> {
    Ok(crate::frame::output::write_atomic(path, |tmp| {
        img.save(tmp).map_err(|e| e.to_string())
    })?)
}

/// Writes a heat map per pair, the contact sheet and `compare.json` into `dir` (created if
/// needed); `heat_scale` overrides every pair's scale. Records the files in the report.
pub fn write_outputs(
    report: &mut CompareReport,
    renders: &[SideRender],
    exposure: f32,
    dir: &Path,
    heat_scale: Option<f32>,
) -> Result<()> {
    if let Some(s) = heat_scale
        && !(s > 0.0 && s.is_finite())
    {
        return Err(CompareError::Invalid(format!(
            "--heat-scale must be a finite number > 0, not {s}"
        )));
    }
    std::fs::create_dir_all(dir).map_err(|e| crate::frame::output::OutputError::Write {
        path: dir.to_path_buf(),
        message: e.to_string(),
    })?;
    for pair in &mut report.pairs {
        if let Some(s) = heat_scale {
            pair.heat_scale = s;
            pair.heat_scale_rule = "given".into();
        }
        let path = dir.join(heat_map_name(pair));
        let map = crate::report::common::legend::with_legend(
            &heat_map(pair, renders)?,
            "largest |difference| of linear RGB (square-root scale)",
            "0",
            &format!("{:.2e}", pair.heat_scale),
            "black: equal; magenta: hit/miss or material differs",
        );
        save_png(&map, &path)?;
        pair.heat_map = Some(path);
    }
    #[cfg(feature = "plots")]
    {
        let sheet_path = dir.join("contact-sheet.png");
        save_png(&contact_sheet(report, renders, exposure)?, &sheet_path)?;
        report.contact_sheet = Some(sheet_path);
    }
    #[cfg(not(feature = "plots"))]
    let _ = exposure;
    let json_path = dir.join("compare.json");
    report.json = Some(json_path.clone());
    let json = crate::report::common::schema::to_json(
        crate::report::common::schema::names::COMPARE,
        report,
    )
    .map_err(|e| crate::frame::output::OutputError::Write {
        path: json_path.clone(),
        message: e.to_string(),
    })?;
    crate::frame::output::write_file_atomic(&json_path, json)?;
    Ok(())
}

/// A side's caption on the contact sheet: `N · label`, the device, and the driver information
/// (Mesa's version is there) then the driver and its version, so two versions of one driver
/// look different.
pub fn caption(info: &SideInfo) -> [String; 3] {
    let d = &info.device;
    let driver = if d.driver_info.trim().is_empty() {
        format!("{} {}", d.driver_name, d.driver_version)
    } else {
        format!("{} · {} {}", d.driver_info, d.driver_name, d.driver_version)
    };
    [
        format!("{} · {}", info.index, info.label),
        d.name.clone(),
        driver.trim().to_string(),
    ]
}

/// Cell size of the contact sheet for a frame: small frames are enlarged by a whole factor
/// (pixels stay crisp), large ones shrunk to 512 pixels wide.
#[cfg(feature = "plots")]
pub(super) fn cell_size(w: u32, h: u32) -> (u32, u32) {
    if w >= 512 {
        let cw = 512;
        (cw, (u64::from(h) * 512 / u64::from(w)).max(1) as u32)
    } else {
        let k = 256u32.div_ceil(w).clamp(1, 8);
        (w * k, h * k)
    }
}

#[cfg(feature = "plots")]
pub(super) fn fit(img: &RgbImage, (cw, ch): (u32, u32)) -> RgbImage {
    let filter = if cw >= img.width() {
        image::imageops::FilterType::Nearest
    } else {
        image::imageops::FilterType::Triangle
    };
    image::imageops::resize(img, cw, ch, filter)
}

/// Shortens text to about `px` pixels at `size` points (with an ellipsis).
#[cfg(feature = "plots")]
pub(super) fn clip(text: &str, px: u32, size: u32) -> String {
    let max = ((px as f32) / (size as f32 * 0.52)).max(4.0) as usize;
    if text.chars().count() <= max {
        text.to_string()
    } else {
        let mut s: String = text.chars().take(max - 1).collect();
        s.push('…');
        s
    }
}

/// A heat map's scale in words: `scale 1.2e-3 (p99; max 7.5e-1)`.
pub fn scale_words(p: &PairReport) -> String {
    format!(
        "scale {:.1e} ({}; max {:.1e})",
        p.heat_scale, p.heat_scale_rule, p.stats.max_abs_interior
    )
}

/// The contact sheet: the sides' tone-mapped renders in a row, each captioned with its label,
/// device, driver and version, then every compared pair's heat map captioned with its metrics
/// and scale (feature `plots`).
#[cfg(feature = "plots")]
pub fn contact_sheet(
    report: &CompareReport,
    renders: &[SideRender],
    exposure: f32,
) -> Result<RgbImage> {
    use plotters::prelude::*;
    const GAP: u32 = 8;
    const CAPTION: u32 = 54;
    const FOOTER: u32 = 24;
    let (w, h) = (report.settings.width, report.settings.height);
    let (cw, ch) = cell_size(w, h);
    let cols = renders.len() as u32;
    let pair_rows = (report.pairs.len() as u32).div_ceil(cols);
    let rows = 1 + pair_rows;
    let sw = GAP + cols * (cw + GAP);
    let sh = GAP + rows * (CAPTION + ch + GAP) + FOOTER;
    let mut sheet: RgbImage = ImageBuffer::from_pixel(sw, sh, Rgb([255, 255, 255]));
    let mut captions: Vec<(i32, i32, String, String, String)> = Vec::new();
    let origin = |slot: u32| {
        let (col, row) = (slot % cols, slot / cols);
        (GAP + col * (cw + GAP), GAP + row * (CAPTION + ch + GAP))
    };
    for (k, r) in renders.iter().enumerate() {
        let (x, y) = origin(k as u32);
        let img = fit(&crate::frame::output::to_rgb8(&r.frame, exposure), (cw, ch));
        image::imageops::replace(&mut sheet, &img, i64::from(x), i64::from(y + CAPTION));
        let [label, device, driver] = caption(&r.info);
        captions.push((
            x as i32,
            y as i32,
            clip(&label, cw, 14),
            clip(&device, cw, 12),
            clip(&driver, cw, 12),
        ));
    }
    for (k, p) in report.pairs.iter().enumerate() {
        let (x, y) = origin(cols + k as u32);
        let img = fit(&heat_map(p, renders)?, (cw, ch));
        image::imageops::replace(&mut sheet, &img, i64::from(x), i64::from(y + CAPTION));
        let s = &p.stats;
        captions.push((
            x as i32,
            y as i32,
            clip(&format!("{} vs {}: {}", p.a, p.b, p.verdict()), cw, 14),
            clip(
                &format!(
                    "RMSE {:.2e} · {} interior · {} flips",
                    s.rmse, s.interior_differ, s.flips
                ),
                cw,
                12,
            ),
            clip(&scale_words(p), cw, 12),
        ));
    }
    crate::report::common::plot::ensure_font();
    let footer = format!(
        "{} · {}x{} · tolerance {:.1e} · heat maps: black equal, ramp up to the scale, magenta = hit/miss or material flip",
        report.scene, w, h, report.tolerance
    );
    let mut buf = sheet.into_raw();
    {
        let root =
            crate::report::common::plot::Glyphs(BitMapBackend::with_buffer(&mut buf, (sw, sh)))
                .into_drawing_area();
        let title = (crate::report::common::plot::FAMILY, 14)
            .into_font()
            .color(&BLACK);
        let small = (crate::report::common::plot::FAMILY, 12)
            .into_font()
            .color(&RGBColor(70, 70, 70));
        let draw = |t: &str, pos: (i32, i32), style: &TextStyle| {
            root.draw(&Text::new(t.to_string(), pos, style.clone()))
                .map_err(|e| CompareError::Invalid(format!("drawing the contact sheet: {e}")))
        };
        for (x, y, line1, line2, line3) in &captions {
            draw(line1, (*x, *y + 2), &title)?;
            draw(line2, (*x, *y + 20), &small)?;
            draw(line3, (*x, *y + 36), &small)?;
        }
        draw(
            &clip(&footer, sw - 2 * GAP, 12),
            (GAP as i32, (sh - FOOTER + 4) as i32),
            &small,
        )?;
        root.present()
            .map_err(|e| CompareError::Invalid(format!("drawing the contact sheet: {e}")))?;
    }
    Ok(ImageBuffer::from_raw(sw, sh, buf).expect("the buffer holds the sheet"))
}

/// The printed table: the sides (device, driver, version, process, time), then one row per
/// pair with every metric, then each pair's worst pixel and failures.
pub fn table(report: &CompareReport) -> String {
    let s = &report.settings;
    let mut out = format!(
        "{} at {}x{}, {} (Vulkan sides: {} kernel, workgroup {}x{}, tile {}x{}), scene hash {}\n\nsides\n",
        report.scene,
        s.width,
        s.height,
        s.precision,
        s.kernel.name(),
        s.workgroup[0],
        s.workgroup[1],
        s.tile[0],
        s.tile[1],
        report.scene_hash
    );
    out.push_str(&columns(&side_rows(report)));
    for i in &report.sides {
        if let Some(m) = &i.frame {
            let how = if m.backend == "vulkan" {
                format!(
                    "{} kernel, workgroup {}x{}, tile {}x{}",
                    m.kernel, m.workgroup[0], m.workgroup[1], m.tile[0], m.tile[1]
                )
            } else {
                format!("{} CPU reference", m.precision)
            };
            out.push_str(&format!(
                "  side {} '{}' is a saved frame of {}, rendered on {} by sdfmarch {} ({how})\n",
                i.index,
                i.label,
                m.scene,
                if m.host.is_empty() { "?" } else { &m.host },
                m.sdfmarch_version,
            ));
        }
    }
    for w in &report.warnings {
        out.push_str(&format!("warning: {w}\n"));
    }
    for i in report.sides.iter().filter(|i| i.backend == "vulkan") {
        let note = crate::render::workgroup_note(
            &i.device.device_type,
            i.device.subgroup_size,
            s.workgroup,
        );
        if let Some(note) = note {
            out.push_str(&format!("note: side {} '{}': {note}\n", i.index, i.label));
        }
    }
    out.push_str(&format!(
        "\npairs (B against A; interior tolerance {:.1e} per linear RGB channel)\n",
        report.tolerance
    ));
    out.push_str(&columns(&pair_rows(report)));
    out.push('\n');
    for p in &report.pairs {
        let d = &p.stats;
        let worst = match d.worst {
            Some(w) => format!(
                "worst pixel ({}, {}): {} [{:.6}, {:.6}, {:.6}] vs {} [{:.6}, {:.6}, {:.6}]",
                w.x, w.y, p.a_label, w.a[0], w.a[1], w.a[2], p.b_label, w.b[0], w.b[1], w.b[2]
            ),
            None => "identical colours".into(),
        };
        let region = d
            .region
            .map(|r| {
                format!(
                    "; differences within {}x{} at ({}, {})",
                    r.width, r.height, r.x, r.y
                )
            })
            .unwrap_or_default();
        let map = p
            .heat_map
            .as_ref()
            .map(|m| format!("; heat map {} ({})", m.display(), scale_words(p)))
            .unwrap_or_default();
        out.push_str(&format!(
            "  {}-{} {} vs {}: {worst}{region}{map}\n",
            p.a, p.b, p.a_label, p.b_label
        ));
        if let Some(v) = &p.oracle {
            out.push_str(&format!(
                "      (the row above compares the two images as drawn: a renderer stops within its \
                 epsilon of a surface and shades that point, the oracle shades the surface itself; \
                 the verdict below judges side {} pixel by pixel at both points. Depths are along \
                 the ray: a ray grazing a surface stops up to epsilon / sin(angle) before it)\n",
                v.side
            ));
            out.push_str(&format!(
                "      side {} judged by the oracle: {}\n",
                v.side,
                v.line()
            ));
            for e in &v.examples {
                out.push_str(&format!("        wrong: {e}\n"));
            }
        }
        for f in &p.failures {
            out.push_str(&format!("      FAIL: {f}\n"));
        }
    }
    for line in report.unclean_sides() {
        out.push_str(&format!("  {line}\n"));
    }
    out.push_str(&ranking_text(report));
    out.push_str(&explain_text(report));
    out.push_str(&format!("\n{}\n", verdict_line(report)));
    out
}

/// The last line: PASS, FAIL, or that no threshold was given (which is not a pass).
pub fn verdict_line(report: &CompareReport) -> String {
    let n = report.pairs.len();
    if !report.pass {
        "FAIL: some pairs exceed the thresholds or have pixels a side did not compute".into()
    } else if !report.checked {
        format!(
            "NO THRESHOLDS GIVEN: {n} pair{} compared, nothing checked (give --max-rmse, \
             --max-interior-pixels or --max-flips to check)",
            if n == 1 { "" } else { "s" }
        )
    } else {
        "PASS: every pair is within the thresholds".into()
    }
}

/// The ranking by distance to the referee, when there is one.
fn ranking_text(report: &CompareReport) -> String {
    let Some(r) = report.pair_choice.reference() else {
        return String::new();
    };
    let label = report
        .sides
        .get(r - 1)
        .map(|s| s.label.as_str())
        .unwrap_or("?");
    let oracle = report.ranking.iter().any(|e| e.excused.is_some());
    let mut out = if oracle {
        format!(
            "\nranking by distance to the referee, side {r} '{label}' (wrong pixels + colour \
             differences beyond the tolerance, then RMSE over the pixels it compares; those it \
             excuses are not counted)\n"
        )
    } else {
        format!(
            "\nranking by distance to the referee, side {r} '{label}' (interior pixels beyond \
             the tolerance + flips, then RMSE)\n"
        )
    };
    let mut head = if oracle {
        vec![
            "place",
            "side",
            "wrong + colour",
            "excused",
            "RMSE",
            "max colour |Δ|",
        ]
    } else {
        vec![
            "place",
            "side",
            "interior + flips",
            "RMSE",
            "max interior |Δ|",
        ]
    };
    let mut rows = vec![head.drain(..).map(String::from).collect::<Vec<_>>()];
    for e in &report.ranking {
        let mut row = vec![e.place.to_string(), format!("{} '{}'", e.index, e.label)];
        match e.excused {
            Some(x) if oracle => {
                row.push(format!("{} + {}", e.flips, e.interior_differ));
                row.push(x.to_string());
            }
            _ => row.push(format!("{} + {}", e.interior_differ, e.flips)),
        }
        row.push(sci(e.rmse));
        row.push(sci(f64::from(e.max_abs_interior)));
        rows.push(row);
    }
    out.push_str(&columns(&rows));
    out
}

/// What `--explain` found, when it ran.
fn explain_text(report: &CompareReport) -> String {
    if report.explanations.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "\nexplain: the differing pairs rendered again with the kernel's software builtins \
         (what vanishes is the swapped builtins' doing)\n",
    );
    for i in report.sides.iter().filter(|i| !i.builtins.is_empty()) {
        let words: Vec<String> = i
            .builtins
            .iter()
            .map(|b| format!("{} {:.2e} ({:.1} ULP)", b.builtin, b.max_abs, b.max_ulps))
            .collect();
        out.push_str(&format!(
            "  probe of side {} '{}': {}\n",
            i.index,
            i.label,
            words.join(", ")
        ));
    }
    for e in &report.explanations {
        out.push_str(&format!(
            "  {}-{} {} vs {}: {} interior, {} flips, RMSE {}\n",
            e.a,
            e.b,
            e.labels.0,
            e.labels.1,
            e.interior_differ,
            e.flips,
            sci(e.rmse)
        ));
        let gone = |before: bool, p: f64| {
            if before {
                format!(" ({} % vanish)", super::share(p))
            } else {
                String::new()
            }
        };
        for w in &e.swaps {
            out.push_str(&format!(
                "      software {}: {} interior{}, {} flips{}, RMSE {}{}\n",
                w.swap,
                w.interior_differ,
                gone(e.interior_differ > 0, w.interior_vanished),
                w.flips,
                gone(e.flips > 0, w.flips_vanished),
                sci(w.rmse),
                gone(e.rmse > 0.0, w.rmse_vanished)
            ));
        }
        out.push_str(&format!("      => {}\n", e.summary));
    }
    out
}

/// The rows of the sides' table: device, driver, version, process, time.
fn side_rows(report: &CompareReport) -> Vec<Vec<String>> {
    let mut rows = vec![
        [
            "#", "label", "backend", "device", "driver", "version", "api", "subgroup", "process",
            "time",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for i in &report.sides {
        rows.push(vec![
            i.index.to_string(),
            i.label.clone(),
            format!("{} {}", i.backend, i.precision),
            i.device.name.clone(),
            crate::render::driver_words(&i.device.driver_name, &i.device.driver_info)
                .as_str()
                .to_string(),
            i.device.driver_version.clone(),
            if i.device.api_version.is_empty() {
                "-".into()
            } else {
                i.device.api_version.clone()
            },
            if i.device.subgroup_size == 0 {
                "-".into()
            } else {
                i.device.subgroup_size.to_string()
            },
            match i.child_pid {
                Some(pid) => {
                    let env: Vec<String> = i
                        .env
                        .iter()
                        .filter(|(k, _)| k != "VK_ICD_FILENAMES" && k != "VK_DRIVER_FILES")
                        .map(|(k, v)| format!("{k}={v}"))
                        .collect();
                    format!("child {pid} {}", env.join(" "))
                        .trim_end()
                        .to_string()
                }
                None if i.frame.is_some() => "file".into(),
                None => "this".into(),
            },
            format!("{:.3} s", i.wall_s),
        ]);
    }
    rows
}

/// The rows of the pairs' table: every metric and the verdict.
fn pair_rows(report: &CompareReport) -> Vec<Vec<String>> {
    let mut rows = vec![
        [
            "A-B",
            "max|Δ|",
            "RMSE",
            "PSNR dB",
            "agree",
            "interior differ",
            "flip",
            "depth ulps max/mean",
            "steps differ (max, mean)",
            "result",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for p in &report.pairs {
        let d = &p.stats;
        rows.push(vec![
            format!("{}-{}", p.a, p.b),
            sci(f64::from(d.max_abs)),
            sci(d.rmse),
            if d.psnr.is_finite() {
                format!("{:.1}", d.psnr)
            } else {
                "∞".into()
            },
            format!("{} ({})", d.agree, pct(p.percent.agree)),
            format!("{} ({})", d.interior_differ, pct(p.percent.interior_differ)),
            format!("{} ({})", d.flips, pct(p.percent.flips)),
            format!("{} / {:.2}", d.max_depth_ulps, d.mean_depth_ulps),
            format!(
                "{} ({}, {:.3})",
                d.step_differ, d.max_step_diff, d.mean_step_diff
            ),
            p.verdict().into(),
        ]);
    }
    rows
}
