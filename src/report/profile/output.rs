//! The profile's outputs: the ranked table, CSV, JSON and the heat map.

use std::path::{Path, PathBuf};

#[cfg(feature = "plots")]
use image::RgbImage;
#[cfg(feature = "plots")]
use plotters::prelude::*;
#[cfg(feature = "plots")]
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::render::tuning::TuningEntry;
#[cfg(feature = "plots")]
use crate::report::common::plot::{FAMILY, ensure_font};

use super::*;

pub(super) fn ms(ns: f64) -> f64 {
    ns * 1e-6
}

pub(super) fn pair(v: [u32; 2]) -> String {
    format!("{}x{}", v[0], v[1])
}

impl Profile {
    /// The fastest configuration.
    pub fn best(&self) -> &Entry {
        &self.entries[0]
    }

    /// The default configuration's entry.
    pub fn default_entry(&self) -> &Entry {
        self.entries
            .iter()
            .find(|e| e.is_default)
            .expect("a profile always measures the default")
    }

    /// The rank (1 = fastest) of the default configuration.
    pub fn default_rank(&self) -> usize {
        1 + self
            .entries
            .iter()
            .position(|e| e.is_default)
            .expect("a profile always measures the default")
    }

    /// The entries whose image differs from the default's.
    pub fn mismatches(&self) -> Vec<&Entry> {
        self.entries
            .iter()
            .filter(|e| e.differing_pixels > 0)
            .collect()
    }

    /// The entries with pixels the driver did not let the kernel finish.
    pub fn loop_limited(&self) -> Vec<&Entry> {
        self.entries
            .iter()
            .filter(|e| e.loop_limited_pixels > 0)
            .collect()
    }

    /// The median of the ranking time of an entry, in nanoseconds.
    pub fn ranked_ns(&self, e: &Entry) -> f64 {
        rank_metric(e, self.rank_by)
    }

    /// The entry of a configuration.
    pub fn entry(&self, config: Configuration) -> Option<&Entry> {
        self.entries.iter().find(|e| e.config == config)
    }

    /// The ranked table, one line per configuration.
    pub fn table(&self) -> String {
        let mut out = format!(
            "{:>4}  {:<9}  {:<9}  {:>5}  {:>26}  {:>9}  {:>9}  {:>8}  {:>6}  {:>12}  {:>12}\n",
            "rank",
            "workgroup",
            "tile",
            "tiles",
            "GPU ms median [min, max]",
            "kernel ms",
            "wall ms",
            "Mrays/s",
            "vs def",
            "host µs/disp",
            "idle µs/disp"
        );
        for (i, e) in self.entries.iter().enumerate() {
            let gpu = e
                .gpu
                .as_ref()
                .map(|g| {
                    format!(
                        "{:.3} [{:.3}, {:.3}]",
                        ms(g.median_ns),
                        ms(g.min_ns),
                        ms(g.max_ns)
                    )
                })
                .unwrap_or_else(|| "-".into());
            let kernel = e
                .kernel
                .as_ref()
                .map(|k| format!("{:.3}", ms(k.median_ns)))
                .unwrap_or_else(|| "-".into());
            let rays = match (self.rank_by, e.gpu_rays_per_s) {
                (RankBy::Gpu, Some(r)) => r,
                _ => e.wall_rays_per_s,
            };
            let us = |v: Option<f64>| {
                v.map(|v| format!("{:.1}", v * 1e-3))
                    .unwrap_or_else(|| "-".into())
            };
            out += &format!(
                "{:>4}  {:<9}  {:<9}  {:>5}  {:>26}  {:>9}  {:>9.3}  {:>8.3}  {:>5.2}x  {:>12}  {:>12}{}{}\n",
                i + 1,
                pair(e.config.workgroup),
                pair(e.config.tile),
                e.tiles,
                gpu,
                kernel,
                ms(e.wall.median_ns),
                rays * 1e-6,
                e.speedup,
                us(e.host_overhead_per_dispatch_ns),
                us(e.gpu_gap_per_dispatch_ns),
                if e.is_default { "  (default)" } else { "" },
                if e.differing_pixels > 0 {
                    format!("  IMAGE DIFFERS in {} pixels", e.differing_pixels)
                } else {
                    String::new()
                },
            );
            if e.loop_limited_pixels > 0 {
                out.pop();
                out += &format!(
                    "  NOT COMPUTED: {} pixels (driver loop limit)\n",
                    e.loop_limited_pixels
                );
            }
        }
        out
    }

    /// The notes on the device: workgroups that leave SIMD lanes idle, configurations with
    /// pixels the driver did not compute.
    fn device_notes(&self) -> String {
        let mut out = String::new();
        let idle: Vec<String> = self
            .workgroups
            .iter()
            .filter(|&&wg| {
                let d = &self.device;
                crate::render::workgroup_note(&d.device_type, d.subgroup_size, wg).is_some()
            })
            .map(|&wg| pair(wg))
            .collect();
        if !idle.is_empty() {
            out += &format!(
                "note: workgroups {} leave SIMD lanes idle on this device (subgroups of {}{}); \
                 the kernel keeps those lanes out of its work, so their images are the same\n",
                idle.join(", "),
                self.device.subgroup_size,
                if self.device.device_type == "cpu" {
                    ", filled one workgroup row at a time"
                } else {
                    ""
                }
            );
        }
        let cut = self.loop_limited();
        if !cut.is_empty() {
            out += &format!(
                "not computed: {} configurations have pixels the driver ended the kernel's loops \
                 in before they were done (its loop limit), so their images are no measurement \
                 of the scene: {}\n",
                cut.len(),
                cut.iter()
                    .map(|e| format!("{} ({} pixels)", e.config, e.loop_limited_pixels))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        out
    }

    /// The conclusions: the best configuration and its speed-up over the default, the
    /// per-dispatch overhead, and whether every image matched the default's.
    pub fn summary(&self) -> String {
        let best = self.best();
        let def = self.default_entry();
        let what = match self.rank_by {
            RankBy::Gpu => "GPU",
            RankBy::Wall => "wall",
        };
        let spread = |e: &Entry| match (self.rank_by, &e.gpu) {
            (RankBy::Gpu, Some(g)) => (g.min_ns, g.max_ns),
            _ => (e.wall.min_ns, e.wall.max_ns),
        };
        let verdict = if best.is_default {
            "the default is the fastest configuration measured".to_string()
        } else if spread(best).1 < spread(def).0 {
            "clear: its slowest run beat the default's fastest".to_string()
        } else {
            "within noise: its run range overlaps the default's".to_string()
        };
        let mut out = format!(
            "best: {} — median {what} {:.3} ms, {:.2}x the speed of the default ({}: {:.3} ms, rank {} of {}); {verdict}\n",
            best.config,
            ms(self.ranked_ns(best)),
            best.speedup,
            def.config,
            ms(self.ranked_ns(def)),
            self.default_rank(),
            self.entries.len()
        );
        let fit = |f: &Option<OverheadFit>, name: &str| match f {
            Some(f) => {
                let (lo, hi) = f
                    .per_workgroup
                    .iter()
                    .map(|s| s.ns_per_dispatch)
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    });
                format!(
                    "{name} {:.1} µs (workgroups range {:.1} to {:.1})",
                    f.ns_per_dispatch * 1e-3,
                    lo * 1e-3,
                    hi * 1e-3
                )
            }
            None => format!("{name} n/a"),
        };
        if let Some(f) = &self.overhead_wall {
            out += &format!(
                "per-dispatch overhead (median over {} workgroups of the slope of median time \
                 against dispatches per frame, same image): {}, {}\n",
                f.per_workgroup.len(),
                fit(&self.overhead_wall, "wall"),
                fit(&self.overhead_gpu, "GPU")
            );
        }
        if let Some(idle) = self.gpu_idle_per_dispatch_ns {
            out += &format!(
                "device idle between dispatches ((frame GPU time − kernel time) / dispatches, median \
                 over the configurations with several dispatches): {:.1} µs per dispatch\n",
                idle * 1e-3
            );
        }
        if let Some([a, b]) = self.load_average {
            if a.max(b) > self.host_cores as f64 {
                out += &format!(
                    "note: the host was busy (load average {a:.1} before, {b:.1} after, on {} \
                     cores): other processes competed for the CPU, so times are noisy; compare \
                     the [min, max] ranges before trusting a ranking\n",
                    self.host_cores
                );
            }
        }
        out += &self.device_notes();
        let bad = self.mismatches();
        if bad.is_empty() {
            out += &format!(
                "images: every render of all {} configurations is bit-identical to the default's\n",
                self.entries.len()
            );
        } else {
            out += &format!(
                "images: {} configurations rendered a different image than the default (a bug): {}\n",
                bad.len(),
                bad.iter()
                    .map(|e| format!("{} ({} pixels)", e.config, e.differing_pixels))
                    .collect::<Vec<_>>()
                    .join("; ")
            );
        }
        out
    }

    /// The entries as CSV (ranked; times in milliseconds, overheads in microseconds; empty
    /// fields where there are no timestamps).
    pub fn to_csv(&self) -> String {
        let mut out = String::from(
            "rank,workgroup_x,workgroup_y,tile_w,tile_h,tiles,batches,default,on_grid,\
             gpu_median_ms,gpu_min_ms,gpu_max_ms,kernel_median_ms,wall_median_ms,wall_min_ms,\
             wall_max_ms,gpu_mrays_per_s,wall_mrays_per_s,speedup,speedup_wall,\
             host_overhead_per_dispatch_us,gpu_gap_per_dispatch_us,differing_pixels\n",
        );
        let opt = |v: Option<f64>| v.map(|v| format!("{v}")).unwrap_or_default();
        for (i, e) in self.entries.iter().enumerate() {
            let g = e.gpu.as_ref();
            let row = [
                (i + 1).to_string(),
                e.config.workgroup[0].to_string(),
                e.config.workgroup[1].to_string(),
                e.config.tile[0].to_string(),
                e.config.tile[1].to_string(),
                e.tiles.to_string(),
                e.batches.to_string(),
                e.is_default.to_string(),
                e.on_grid.to_string(),
                opt(g.map(|g| ms(g.median_ns))),
                opt(g.map(|g| ms(g.min_ns))),
                opt(g.map(|g| ms(g.max_ns))),
                opt(e.kernel.as_ref().map(|k| ms(k.median_ns))),
                format!("{}", ms(e.wall.median_ns)),
                format!("{}", ms(e.wall.min_ns)),
                format!("{}", ms(e.wall.max_ns)),
                opt(e.gpu_rays_per_s.map(|r| r * 1e-6)),
                format!("{}", e.wall_rays_per_s * 1e-6),
                format!("{}", e.speedup),
                format!("{}", e.speedup_wall),
                opt(e.host_overhead_per_dispatch_ns.map(|v| v * 1e-3)),
                opt(e.gpu_gap_per_dispatch_ns.map(|v| v * 1e-3)),
                e.differing_pixels.to_string(),
            ];
            out += &row.join(",");
            out.push('\n');
        }
        out
    }

    /// The profile as pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a profile serialises")
    }

    /// The heat map: one cell per workgroup (column) × tile (row), coloured by speed relative
    /// to the fastest cell (bright = fast), labelled with the median ranking time and the
    /// speed-up over the default; the best cell is outlined in red, the default's in white.
    /// (Feature `plots`.)
    #[cfg(feature = "plots")]
    pub fn heat_map(&self) -> RgbImage {
        ensure_font();
        let (cw, ch) = (104i32, 56i32);
        let (left, top, bottom, right) = (96i32, 78i32, 44i32, 16i32);
        let nx = self.workgroups.len() as i32;
        let ny = self.tiles.len() as i32;
        let width = (left + cw * nx + right).max(560) as u32;
        let height = (top + ch * ny + bottom) as u32;
        let mut buf = vec![0u8; width as usize * height as usize * 3];
        let best_ns = self
            .entries
            .iter()
            .filter(|e| e.on_grid)
            .map(|e| self.ranked_ns(e))
            .fold(f64::INFINITY, f64::min);
        {
            let root = BitMapBackend::with_buffer(&mut buf, (width, height)).into_drawing_area();
            // Drawing into a memory buffer of the right size cannot fail; errors are ignored so
            // that a font problem costs text, not the report.
            let _ = root.fill(&WHITE);
            let font = |size: f64| (FAMILY, size).into_font();
            let centre = Pos::new(HPos::Center, VPos::Center);
            let what = match self.rank_by {
                RankBy::Gpu => "GPU",
                RankBy::Wall => "wall",
            };
            let title = format!(
                "{} {}x{} on {}",
                self.scene, self.width, self.height, self.device.name
            );
            let _ = root.draw(&Text::new(title, (10, 8), font(15.0).color(&BLACK)));
            let sub = format!(
                "median {what} time of {} repeats; colour = speed vs the fastest cell; ×: speed-up over the default",
                self.repeats
            );
            let _ = root.draw(&Text::new(sub, (10, 30), font(12.0).color(&BLACK)));
            let _ = root.draw(&Text::new(
                "red frame: best, white frame: default",
                (10, 48),
                font(12.0).color(&BLACK),
            ));
            for (ix, &wg) in self.workgroups.iter().enumerate() {
                let x = left + cw * ix as i32 + cw / 2;
                let _ = root.draw(&Text::new(
                    pair(wg),
                    (x, top + ch * ny + 12),
                    font(13.0).color(&BLACK).pos(centre),
                ));
            }
            let _ = root.draw(&Text::new(
                "workgroup",
                (left + cw * nx / 2, top + ch * ny + 32),
                font(13.0).color(&BLACK).pos(centre),
            ));
            let _ = root.draw(&Text::new("tile", (8, top - 10), font(13.0).color(&BLACK)));
            for (iy, &tile) in self.tiles.iter().enumerate() {
                let y = top + ch * iy as i32 + ch / 2;
                let _ = root.draw(&Text::new(
                    pair(tile),
                    (left - 8, y),
                    font(13.0)
                        .color(&BLACK)
                        .pos(Pos::new(HPos::Right, VPos::Center)),
                ));
                for (ix, &workgroup) in self.workgroups.iter().enumerate() {
                    let (x0, y0) = (left + cw * ix as i32, top + ch * iy as i32);
                    let Some(e) = self.entry(Configuration { workgroup, tile }) else {
                        continue;
                    };
                    let rel = (best_ns / self.ranked_ns(e)).clamp(0.0, 1.0);
                    let c = ViridisRGB.get_color(rel as f32);
                    let _ = root.draw(&Rectangle::new(
                        [(x0 + 1, y0 + 1), (x0 + cw - 1, y0 + ch - 1)],
                        c.filled(),
                    ));
                    let ink = if rel > 0.55 { BLACK } else { WHITE };
                    let _ = root.draw(&Text::new(
                        format!("{:.2} ms", ms(self.ranked_ns(e))),
                        (x0 + cw / 2, y0 + ch / 2 - 9),
                        font(13.0).color(&ink).pos(centre),
                    ));
                    let _ = root.draw(&Text::new(
                        format!("{:.2}×", e.speedup),
                        (x0 + cw / 2, y0 + ch / 2 + 10),
                        font(12.0).color(&ink).pos(centre),
                    ));
                    let frame = if e.config == self.best().config {
                        Some(RED)
                    } else if e.is_default {
                        Some(WHITE)
                    } else {
                        None
                    };
                    if let Some(col) = frame {
                        for k in 1..4 {
                            let _ = root.draw(&Rectangle::new(
                                [(x0 + k, y0 + k), (x0 + cw - k, y0 + ch - k)],
                                col.stroke_width(1),
                            ));
                        }
                    }
                }
            }
            let _ = root.present();
        }
        RgbImage::from_raw(width, height, buf).expect("the buffer has width × height × 3 bytes")
    }

    /// Writes `<prefix>.csv`, `<prefix>.json` and, with the feature `plots`, `<prefix>.png`
    /// (each atomically).
    pub fn write(&self, prefix: &Path) -> Result<Written> {
        let with = |ext: &str| {
            let mut name = prefix.as_os_str().to_owned();
            name.push(".");
            name.push(ext);
            PathBuf::from(name)
        };
        let written = Written {
            csv: with("csv"),
            json: with("json"),
            png: crate::report::common::plot::ENABLED.then(|| with("png")),
        };
        let text = |path: &Path, body: String| {
            crate::frame::output::write_file_atomic(path, body.as_bytes()).map_err(|e| {
                ProfileError::Write {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }
            })
        };
        text(&written.csv, self.to_csv())?;
        text(&written.json, self.to_json())?;
        #[cfg(feature = "plots")]
        if let Some(png) = &written.png {
            let img = self.heat_map();
            crate::frame::output::write_atomic(png, |tmp| img.save(tmp).map_err(|e| e.to_string()))
                .map_err(|e| ProfileError::Write {
                    path: png.clone(),
                    message: e.to_string(),
                })?;
        }
        Ok(written)
    }

    /// The tuning cache entry of the best configuration.
    pub fn tuning_entry(&self) -> TuningEntry {
        let best = self.best();
        TuningEntry {
            speedup: best.speedup,
            ranked_by: self.rank_by.to_string(),
            ..TuningEntry::new(
                self.key.clone(),
                &self.device.name,
                best.config.workgroup,
                best.config.tile,
                [self.width, self.height],
            )
        }
    }
}
