//! The stability report's tables, JSON and failures.

use super::*;

impl TrigStudy {
    /// The study as text lines.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "trig study: {} on the GPU in f32 against the CPU f32; angles reach {:.0} rad before reduction",
            self.case, self.max_angle
        );
        let _ = writeln!(
            o,
            "  {:<14} {:<9} {:>9} {:>9} {:>6} {:>7}  result",
            "sin/cos", "reduced", "max|Δ|", "RMSE", "flips", "NaN/Inf"
        );
        for r in &self.rows {
            let _ = writeln!(
                o,
                "  {:<14} {:<9} {:>9} {:>9} {:>6} {:>7}  {}",
                r.trig,
                if r.reduced { "yes" } else { "no" },
                sci(f64::from(r.max_abs_interior)),
                sci(r.rmse),
                r.flips,
                r.non_finite,
                if r.within_bounds { "agree" } else { "DISAGREE" }
            );
        }
        o
    }
}

pub(super) fn sci(v: f64) -> String {
    if v == 0.0 {
        "0".to_string()
    } else {
        format!("{v:.1e}")
    }
}

impl StabilityReport {
    /// The properties of the issue that fail, one line each (empty when all hold):
    /// no NaN/Inf pixel in any render; no ghost pixel against the oracle in any render (where
    /// the oracle judged); with Lipschitz handling on, no holes and no overshoots in
    /// a stiff case; no ray out of steps in a far case (`far_*`, where the distance-relative
    /// epsilon must keep the march converging); GPU and CPU agree in both precisions; the
    /// trig study's reduced kernels agree.
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        for c in &self.cases {
            for r in &c.runs {
                if r.non_finite > 0 {
                    out.push(format!(
                        "{} {}: {} NaN/Inf colour channels",
                        c.id(),
                        r.label,
                        r.non_finite
                    ));
                }
                if let Some(k) = r.oracle.filter(|k| k.ghosts > 0) {
                    out.push(format!(
                        "{} {}: {} ghost pixels (a surface where the oracle finds none within the \
                         stop radius)",
                        c.id(),
                        r.label,
                        k.ghosts
                    ));
                }
                if !r.lipschitz {
                    continue;
                }
                if c.group == "stiff" && (r.holes > 0 || r.overshoot_rays > 0) {
                    out.push(format!(
                        "{} {}: {} holes, {} overshooting rays with Lipschitz handling on",
                        c.id(),
                        r.label,
                        r.holes,
                        r.overshoot_rays
                    ));
                }
                if c.name.starts_with("far_") && r.out_of_steps > 0 {
                    out.push(format!(
                        "{} {}: {} rays out of steps",
                        c.id(),
                        r.label,
                        r.out_of_steps
                    ));
                }
            }
            for a in &c.agreement {
                if !a.within_bounds {
                    out.push(format!(
                        "{}: GPU and CPU disagree in {}{} (max|Δ| {:.2e}, {} flips, {} off an edge)",
                        c.id(),
                        a.precision,
                        if a.lipschitz { "" } else { " with Lipschitz off" },
                        a.max_abs_interior,
                        a.flips,
                        a.flips_off_edge
                    ));
                }
            }
        }
        if let Some(t) = &self.trig {
            for r in t.rows.iter().filter(|r| r.reduced && !r.within_bounds) {
                out.push(format!(
                    "{}: reduced angles with {} sin/cos disagree with the CPU",
                    t.case, r.trig
                ));
            }
        }
        out
    }

    /// The report as JSON.
    pub fn to_json(&self) -> String {
        crate::report::common::schema::to_json(
            crate::report::common::schema::names::STABILITY,
            self,
        )
        .unwrap_or_default()
    }

    /// The report as a text table: per case a header (Lipschitz bound, coordinate scale, hit
    /// epsilons per precision), a row per render and a line of GPU-against-CPU agreement.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let _ = writeln!(
            o,
            "stability: {} cases at {}x{}, {}; reference = CPU f64",
            self.cases.len(),
            self.width,
            self.height,
            self.device
                .as_ref()
                .map(|d| format!("GPU = {}", d.name))
                .unwrap_or_else(|| "CPU only".into())
        );
        let _ = writeln!(
            o,
            "holes: reference hit inside its coverage, render missed; edge: missed on the reference's silhouette;\nghosts: hit where the reference missed; out: ran out of steps; over: rays with an overshooting step;\nfallback: degenerate normals; max|Δ|/depth: interior colour / relative depth difference from the reference;\nms: wall time of the render (GPU: with generating and compiling its kernel);\noracle: against the independent oracle (surfaces from the sign of the scene model's field):\nghost = hit with no surface within the stop radius, over = hit behind the first surface,\nhole = missed inside the oracle's coverage, sil = missed on its silhouette, mat = wrong material."
        );
        for c in &self.cases {
            let e32 = &c.epsilons_f32;
            let e64 = &c.epsilons_f64;
            let _ = writeln!(
                o,
                "\n{}  L = {:.2}, coordinates up to {:.3e}; hit epsilon f32 max({:.2e}, {:.2e} t){}, f64 max({:.2e}, {:.2e} t)",
                c.id(),
                c.lipschitz,
                c.coordinate_scale,
                e32.floor,
                e32.rel,
                if e32.guarded { " [guarded]" } else { "" },
                e64.floor,
                e64.rel,
            );
            let _ = writeln!(
                o,
                "  {:<14} {:>7} {:>5} {:>5} {:>6} {:>5} {:>5} {:>8} {:>6} {:>12} {:>8} {:>8} {:>8}  oracle: ghost/over/hole/sil/mat",
                "run",
                "NaN/Inf",
                "holes",
                "edge",
                "ghosts",
                "out",
                "over",
                "fallback",
                "hits",
                "steps mean/max",
                "max|Δ|",
                "depth",
                "ms",
            );
            for r in &c.runs {
                let _ = writeln!(
                    o,
                    "  {:<14} {:>7} {:>5} {:>5} {:>6} {:>5} {:>5} {:>8} {:>6} {:>12} {:>8} {:>8} {:>8.1}  {}",
                    r.label,
                    r.non_finite,
                    r.holes,
                    r.edge_misses,
                    r.ghosts,
                    r.out_of_steps,
                    r.overshoot_rays,
                    r.normal_fallbacks,
                    r.hits,
                    format!("{:.1}/{}", r.mean_steps, r.max_steps),
                    sci(f64::from(r.max_abs_vs_ref)),
                    sci(r.max_rel_depth_vs_ref),
                    r.wall_ms,
                    r.oracle.map_or("-".to_string(), |k| format!(
                        "{}/{}/{}/{}/{}",
                        k.ghosts, k.overshoots, k.holes, k.silhouette, k.material
                    ))
                );
            }
            if !c.agreement.is_empty() {
                let parts: Vec<String> = c
                    .agreement
                    .iter()
                    .map(|a| {
                        format!(
                            "{}{}: max|Δ| {}, {} flips ({} off edge), {}/{} identical, {}",
                            a.precision,
                            if a.lipschitz { "" } else { " L-off" },
                            sci(f64::from(a.max_abs_interior)),
                            a.flips,
                            a.flips_off_edge,
                            a.identical,
                            a.pixels,
                            if a.within_bounds { "agree" } else { "DISAGREE" }
                        )
                    })
                    .collect();
                let _ = writeln!(o, "  GPU vs CPU  {}", parts.join("; "));
            }
            for w in &c.warnings {
                let _ = writeln!(o, "  warning: {}", w.message);
            }
        }
        if let Some(t) = &self.trig {
            o.push('\n');
            o.push_str(&t.table());
        }
        o
    }
}
