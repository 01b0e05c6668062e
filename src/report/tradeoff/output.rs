//! A study's outputs: the table, CSV, JSON and the PNG/SVG plot.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::frame::output as frame_output;

use super::*;
use crate::report::common::csv::csv_field;
#[cfg(feature = "plots")]
use crate::report::common::plot::{axis_number, log_ticks};

impl Tradeoff {
    /// The configurations on the Pareto front, fastest first.
    pub fn front(&self) -> impl Iterator<Item = &Point> {
        self.points.iter().filter(|p| p.pareto)
    }

    /// The baseline point.
    pub fn baseline(&self) -> Option<&Point> {
        self.points.iter().find(|p| p.baseline)
    }

    /// The table printed by `sdfmarch tradeoff`: one row per configuration, fastest first,
    /// `*` marking the Pareto front.
    pub fn table(&self) -> String {
        let mut o = String::new();
        let _ = writeln!(
            o,
            "{} at {}x{} on {} ({}); GPU time = median of {} timestamp sums; reference: CPU f64, \
             {} steps, eps {:e} (floor {:e}), {}",
            self.scene,
            self.width,
            self.height,
            self.device,
            self.driver,
            self.repeats,
            self.reference.settings.max_steps,
            self.reference.settings.hit_epsilon,
            self.reference.settings.hit_epsilon_floor,
            match &self.reference.source {
                ReferenceSource::Computed { seconds, .. } => format!("computed in {seconds:.2} s"),
                ReferenceSource::Cached(p) => format!("cached ({})", p.display()),
            }
        );
        let _ = writeln!(
            o,
            "front: * = no other configuration is at least as fast and as accurate ({}); \
             wrong = flipped or |Δ| > {}",
            self.metric.name(),
            self.tolerance
        );
        let _ = writeln!(
            o,
            "  {:>6} {:>8} {:>4} {:>3} {:>5} {:>3} {:>4} {:>5} {:>9} {:>9} {:>8} {:>7} {:>7} {:>7}  label",
            "steps",
            "eps",
            "ω",
            "lip",
            "norm",
            "ao",
            "prec",
            "kern",
            "GPU ms",
            "RMSE",
            "max|Δ|",
            "wrong%",
            "holes%",
            "steps/px",
        );
        for p in &self.points {
            let c = &p.config;
            let e = &p.errors;
            let _ = writeln!(
                o,
                "{:>1} {:>6} {:>8.1e} {:>4} {:>3} {:>5} {:>3} {:>4} {:>5} {:>9.3} {:>9.3e} {:>8.3e} {:>7.3} {:>7.3} {:>8.1}  {}",
                if p.pareto { "*" } else { "" },
                c.max_steps,
                c.hit_epsilon,
                c.relaxation,
                if c.lipschitz { "on" } else { "off" },
                &normals_name(c.normals)[..4],
                c.ao_samples,
                c.precision,
                &c.variant.name()[..4],
                p.gpu_ms,
                e.rmse,
                e.max_abs,
                e.wrong_percent,
                e.hole_percent,
                e.mean_steps,
                p.label
            );
        }
        for n in &self.notes {
            let _ = writeln!(o, "note: {n}");
        }
        o
    }

    /// CSV: a header and one row per configuration, fastest first.
    pub fn to_csv(&self) -> String {
        let mut o = String::from(
            "label,baseline,pareto,max_steps,hit_epsilon,relaxation,lipschitz,normals,ao_samples,\
             precision,kernel,gpu_ms_median,gpu_ms_min,gpu_ms_max,rmse,max_abs,wrong_pixels,\
             wrong_percent,hole_pixels,hole_percent,mean_steps,out_of_steps\n",
        );
        for p in &self.points {
            let c = &p.config;
            let e = &p.errors;
            let min = p.gpu_ms_runs.iter().copied().fold(f64::INFINITY, f64::min);
            let max = p.gpu_ms_runs.iter().copied().fold(0.0, f64::max);
            let _ = writeln!(
                o,
                "{},{},{},{},{:e},{},{},{},{},{},{},{},{},{},{:e},{:e},{},{},{},{},{},{}",
                csv_field(&p.label),
                p.baseline,
                p.pareto,
                c.max_steps,
                c.hit_epsilon,
                c.relaxation,
                c.lipschitz,
                normals_name(c.normals),
                c.ao_samples,
                c.precision,
                c.variant.name(),
                p.gpu_ms,
                min,
                max,
                e.rmse,
                e.max_abs,
                e.wrong,
                e.wrong_percent,
                e.holes,
                e.hole_percent,
                e.mean_steps,
                e.out_of_steps
            );
        }
        o
    }

    /// Pretty JSON of the whole study.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a tradeoff serialises")
    }

    /// Writes `<prefix>.csv`, `<prefix>.json` and, with the feature `plots`, `<prefix>.png`
    /// and `<prefix>.svg`; returns the paths written.
    pub fn write_all(&self, prefix: &Path) -> Result<Vec<PathBuf>> {
        let with = |ext: &str| {
            let mut s = prefix.as_os_str().to_owned();
            s.push(".");
            s.push(ext);
            PathBuf::from(s)
        };
        let (csv, json) = (with("csv"), with("json"));
        write_text(&csv, &self.to_csv())?;
        write_text(&json, &self.to_json())?;
        #[allow(unused_mut)] // without plots
        let mut written = vec![csv, json];
        #[cfg(feature = "plots")]
        {
            let (png, svg) = (with("png"), with("svg"));
            self.write_png(&png)?;
            self.write_svg(&svg)?;
            written.extend([png, svg]);
        }
        Ok(written)
    }

    /// Writes the plot as PNG (feature `plots`).
    #[cfg(feature = "plots")]
    pub fn write_png(&self, path: &Path) -> Result<()> {
        let (w, h) = PLOT_SIZE;
        let mut buf = vec![0u8; w as usize * h as usize * 3];
        {
            use plotters::prelude::*;
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            self.draw(&root).map_err(|message| TradeoffError::Plot {
                path: path.into(),
                message,
            })?;
        }
        let img = image::RgbImage::from_raw(w, h, buf).expect("buffer of the plot's size");
        frame_output::write_atomic(path, |tmp| img.save(tmp).map_err(|e| e.to_string()))?;
        Ok(())
    }

    /// Writes the plot as SVG (feature `plots`).
    #[cfg(feature = "plots")]
    pub fn write_svg(&self, path: &Path) -> Result<()> {
        let mut text = String::new();
        {
            use plotters::prelude::*;
            let root = SVGBackend::with_string(&mut text, PLOT_SIZE).into_drawing_area();
            self.draw(&root).map_err(|message| TradeoffError::Plot {
                path: path.into(),
                message,
            })?;
        }
        write_text(path, &text)
    }

    /// Draws the plot: error against GPU time on log axes, every configuration a dot, the Pareto
    /// front red and joined, the baseline ringed. Zero errors sit on the bottom edge.
    #[cfg(feature = "plots")]
    fn draw<DB: plotters::prelude::DrawingBackend>(
        &self,
        root: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    ) -> std::result::Result<(), String> {
        use plotters::prelude::*;
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        crate::report::common::plot::ensure_font();
        root.fill(&WHITE).map_err(err)?;
        let m = self.metric;
        let ys: Vec<f64> = self.points.iter().map(|p| m.of(&p.errors)).collect();
        let xs: Vec<f64> = self.points.iter().map(|p| p.gpu_ms).collect();
        let pos_min = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|x| *x > 0.0 && x.is_finite())
                .fold(f64::INFINITY, f64::min)
        };
        let max_of = |v: &[f64]| {
            v.iter()
                .copied()
                .filter(|x| x.is_finite())
                .fold(0.0, f64::max)
        };
        let (mut x0, mut x1) = (pos_min(&xs), max_of(&xs));
        let (mut y0, mut y1) = (pos_min(&ys), max_of(&ys));
        if !x0.is_finite() {
            (x0, x1) = (1e-3, 1.0);
        }
        if !y0.is_finite() {
            (y0, y1) = (1e-6, 1.0);
        }
        let (x0, x1) = (x0 / 1.3, x1 * 1.3);
        let (y0, y1) = (y0 / 2.0, y1 * 2.0);
        let floor = |y: f64| if y > 0.0 && y.is_finite() { y } else { y0 };
        let title = format!(
            "{}: error against GPU time ({}x{}, {})",
            self.scene, self.width, self.height, self.device
        );
        let mut chart = ChartBuilder::on(root)
            .caption(title, (crate::report::common::plot::FAMILY, 20))
            .margin(14)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(
                (x0..x1).log_scale().with_key_points(log_ticks(x0, x1)),
                (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
            )
            .map_err(err)?;
        chart
            .configure_mesh()
            .x_desc("GPU time per frame (ms, median of timestamp sums)")
            .y_desc(m.title())
            .label_style((crate::report::common::plot::FAMILY, 13))
            .axis_desc_style((crate::report::common::plot::FAMILY, 15))
            .y_label_formatter(&|v| axis_number(*v))
            .x_label_formatter(&|v| axis_number(*v))
            .draw()
            .map_err(err)?;
        let others = RGBColor(90, 110, 170);
        chart
            .draw_series(
                self.points
                    .iter()
                    .filter(|p| !p.pareto)
                    .map(|p| Circle::new((p.gpu_ms, floor(m.of(&p.errors))), 4, others.filled())),
            )
            .map_err(err)?
            .label("configuration")
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, others.filled()));
        let front: Vec<(f64, f64)> = self
            .front()
            .map(|p| (p.gpu_ms, floor(m.of(&p.errors))))
            .collect();
        chart
            .draw_series(LineSeries::new(front.iter().copied(), RED.stroke_width(2)))
            .map_err(err)?;
        chart
            .draw_series(front.iter().map(|&xy| Circle::new(xy, 5, RED.filled())))
            .map_err(err)?
            .label("Pareto front")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
        chart
            .draw_series(self.front().map(|p| {
                EmptyElement::at((p.gpu_ms, floor(m.of(&p.errors))))
                    + Text::new(
                        p.label.clone(),
                        (7, -15),
                        (crate::report::common::plot::FAMILY, 12).into_font(),
                    )
            }))
            .map_err(err)?;
        if let Some(b) = self.baseline() {
            chart
                .draw_series(std::iter::once(Circle::new(
                    (b.gpu_ms, floor(m.of(&b.errors))),
                    9,
                    BLACK.stroke_width(2),
                )))
                .map_err(err)?
                .label("baseline (the scene's settings)")
                .legend(|(x, y)| Circle::new((x + 10, y), 6, BLACK.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((crate::report::common::plot::FAMILY, 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(err)?;
        root.present().map_err(err)?;
        Ok(())
    }
}

/// Plot size in pixels.
#[cfg(feature = "plots")]
pub(super) const PLOT_SIZE: (u32, u32) = (1000, 640);

pub(super) fn write_text(path: &Path, text: &str) -> Result<()> {
    frame_output::write_file_atomic(path, text)?;
    Ok(())
}
