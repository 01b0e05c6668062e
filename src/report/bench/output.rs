//! The bench report's table and JSON.

use super::*;

impl BenchReport {
    /// A case by name.
    pub fn case(&self, name: &str) -> Option<&Case> {
        self.cases.iter().find(|c| c.name == name)
    }

    /// The project's targets that this run's cases can check ([`targets`]).
    pub fn check_targets(&self) -> Vec<Target> {
        let mut t = targets(&self.cases);
        t.extend(self.compile.iter().flat_map(compile_targets));
        t.extend(self.compile_scaled.iter().flat_map(compile_targets));
        t
    }

    /// True when every target holds.
    pub fn targets_met(&self) -> bool {
        self.targets.iter().all(|t| t.met)
    }

    /// The report as text: machine and device, one table per case, the ratios, compile times,
    /// the targets.
    pub fn table(&self) -> String {
        use std::fmt::Write as _;
        let mut o = String::new();
        let m = &self.machine;
        let d = &self.device;
        let _ = writeln!(o, "machine: {}", m.describe());
        let _ = writeln!(
            o,
            "device:  {} ({}), driver {} (version {}), Vulkan {}",
            d.name,
            d.device_type,
            crate::render::driver_words(&d.driver_name, &d.driver_info),
            d.driver_version,
            d.api_version
        );
        let cpu = self
            .cases
            .iter()
            .flat_map(|c| &c.runs)
            .find(|r| r.runner == Runner::Cpu)
            .map_or("no cpu runners".into(), |r| {
                format!(
                    "the cpu reference and the hand-written rust port: {}",
                    r.dispatch
                )
            });
        let _ = writeln!(
            o,
            "method:  1 untimed + at least {} timed renders per runner (more for short renders), \
             round-robin; median host wall time with the kernel ready; every Vulkan runner \
             (hand-written included) in tiles {}×{} of workgroups {}×{}, {} tiles a batch, \
             {} batches in flight; {cpu}",
            self.repeats,
            self.tile[0],
            self.tile[1],
            self.workgroup[0],
            self.workgroup[1],
            crate::render::VulkanSettings::default().tiles_per_batch,
            crate::render::VulkanSettings::default().in_flight,
        );
        if let Some(w) = m.load_warning() {
            let _ = writeln!(o, "warning: {w}");
        }
        let note = crate::render::workgroup_note(&d.device_type, d.subgroup_size, self.workgroup);
        if let Some(note) = note {
            let _ = writeln!(o, "note:    {note}");
        }
        if self
            .cases
            .iter()
            .flat_map(|c| &c.runs)
            .any(|r| r.not_computed > 0)
        {
            let _ = writeln!(
                o,
                "warning: some runners did not compute every pixel (NOT COMPUTED below): {} \
                 ended their kernels' loops early (its loop limit), so their times are of \
                 cut-short renders, not of the scene",
                d.name
            );
        }
        for c in &self.cases {
            case_text(&mut o, c);
        }
        scaling_text(&mut o, &self.cases);
        port_text(&mut o, &self.cases);
        for k in self.compile.iter().chain(&self.compile_scaled) {
            compile_text(&mut o, k);
        }
        if !self.targets.is_empty() {
            let _ = writeln!(o, "\ntargets:");
            for t in &self.targets {
                let wrong = if t.wrong_pictures.is_empty() {
                    String::new()
                } else {
                    format!(
                        " — WRONG picture by the oracle: {} (a failed case)",
                        t.wrong_pictures.join(", ")
                    )
                };
                let _ = writeln!(
                    o,
                    "  {:<8} {}: {} ({} {}){wrong}",
                    if t.met { "met" } else { "MISSED" },
                    t.what,
                    target_figure(t.value),
                    if t.at_least { "≥" } else { "≤" },
                    target_figure(t.bound)
                );
            }
        }
        let _ = writeln!(o, "\nbench wall time {:.1} s", self.wall_s);
        o
    }

    /// The report as pretty JSON.
    pub fn to_json(&self) -> String {
        crate::report::common::schema::to_json(crate::report::common::schema::names::BENCH, self)
            .expect("a bench report serialises")
    }
}

/// One case's table: its runners' times, ratios and images.
fn case_text(o: &mut String, c: &Case) {
    use std::fmt::Write as _;
    let _ = writeln!(
        o,
        "\n{} ({} primitives, {}×{}): {:.1} % of pixels hit, {:.1} % of rays skipped by the \
         scene bounds, {:.1} steps per pixel, {} timed renders per runner",
        c.name,
        c.primitives,
        c.width,
        c.height,
        c.coverage_percent,
        c.skipped_percent,
        c.mean_steps,
        c.repeats
    );
    if let Some(j) = c.runs.iter().find_map(|m| m.oracle.as_ref()) {
        let _ = writeln!(
            o,
            "  every runner's picture judged by the oracle at {}×{} (wrong: more than {} % of \
             the pixels wrong, or any not computed; near misses are reported, not failures)",
            j.width, j.height, ORACLE_WRONG_PERCENT
        );
    }
    let _ = writeln!(
        o,
        "  {:<20} {:>10} {:>10} {:>10} {:>12} {:>9} {:>10}  oracle's verdict | image vs specialised",
        "runner", "median s", "GPU s", "Mrays/s", "vs special.", "compile s", "pipeline ms"
    );
    let base = c.run(Runner::Specialised).map(|m| m.rays_per_s);
    for r in &c.runs {
        let vs = base.map_or(String::new(), |b| format!("{:.2}×", r.rays_per_s / b));
        let cut = if r.not_computed > 0 {
            format!(
                "NOT COMPUTED: {} pixels (driver loop limit); ",
                r.not_computed
            )
        } else {
            String::new()
        };
        let image = match &r.agreement {
            None => "(reference)".to_string(),
            Some(a) if a.hit_flips == 0 && a.beyond_tolerance == 0 => {
                format!("same (max |Δ| {:.1e})", a.max_abs)
            }
            Some(a) => format!(
                "{:.3} % differ ({} flips, {} beyond {}), max |Δ| {:.2}",
                a.percent_differing(),
                a.hit_flips,
                a.beyond_tolerance,
                Agreement::TOLERANCE,
                a.max_abs
            ),
        };
        let verdict = r.oracle.as_ref().map_or("not judged".into(), |j| j.cell());
        let _ = writeln!(
            o,
            "  {:<20} {:>10.4} {:>10} {:>10.3} {:>12} {:>9} {:>10}  {cut}{verdict} | {image}",
            r.runner.name(),
            r.median_s,
            r.gpu_s.map_or("-".into(), |g| format!("{g:.4}")),
            r.rays_per_s / 1e6,
            vs,
            r.compile_s.map_or("-".into(), |v| format!("{v:.3}")),
            r.pipeline_s
                .map_or("-".into(), |v| format!("{:.1}", v * 1e3)),
        );
    }
    let ratio = |a, b| c.ratio(a, b).map_or("-".into(), |r| format!("{r:.2}×"));
    let _ = writeln!(
        o,
        "  ratios: specialised/naive {}, specialised/hand-written {}, specialised/all-features {}, specialised/cpu {}, all-features/cpu {}, specialised/cpu port {}, cpu port/cpu {}",
        ratio(Runner::Specialised, Runner::Naive),
        ratio(Runner::Specialised, Runner::HandWritten),
        ratio(Runner::Specialised, Runner::AllFeatures),
        ratio(Runner::Specialised, Runner::Cpu),
        ratio(Runner::AllFeatures, Runner::Cpu),
        ratio(Runner::Specialised, Runner::CpuPort),
        ratio(Runner::CpuPort, Runner::Cpu),
    );
}

/// The cost of the scaled cases against their primitive count, per runner.
fn scaling_text(o: &mut String, cases: &[Case]) {
    use std::fmt::Write as _;
    let scaled: Vec<&Case> = cases
        .iter()
        .filter(|c| c.name.starts_with("scaled-"))
        .collect();
    if scaled.len() > 1 {
        let _ = writeln!(
            o,
            "\ncost against primitive count (time relative to the smallest scene):"
        );
        for r in [
            Runner::Specialised,
            Runner::AllFeatures,
            Runner::Naive,
            Runner::Cpu,
            Runner::CpuPort,
            Runner::HandWritten,
        ] {
            let times: Vec<Option<f64>> = scaled
                .iter()
                .map(|c| c.run(r).map(|m| m.median_s))
                .collect();
            let Some(Some(first)) = times.first().copied() else {
                continue;
            };
            let cells: Vec<String> = scaled
                .iter()
                .zip(&times)
                .map(|(c, t)| match t {
                    Some(t) => format!("{}: {:.2}×", c.primitives, t / first),
                    None => format!("{}: -", c.primitives),
                })
                .collect();
            let _ = writeln!(o, "  {:<20} {}", r.name(), cells.join("  "));
        }
    }
}

/// The CPU reference's time over the hand-written CPU port's, per case: informational, no
/// target bounds it.
fn port_text(o: &mut String, cases: &[Case]) {
    use std::fmt::Write as _;
    let cells: Vec<String> = cases
        .iter()
        .filter_map(|c| Some(format!("{}: {:.2}×", c.name, c.cpu_reference_over_port?)))
        .collect();
    if !cells.is_empty() {
        let _ = writeln!(
            o,
            "\ncpu reference / cpu port (median times; how much slower the tree interpreter is \
             than the hand-written rust port; informational, no target): {}",
            cells.join("  ")
        );
    }
}

/// The spread of a compile figure `median` ([`super::process::combine_runs`]'s) over its runs:
/// `, the median of 3 runs (min / median / max 0.010 / 0.012 / 0.020 s; …)`, or nothing for one
/// run.
fn runs_text(median: f64, runs: &[f64]) -> String {
    if runs.len() < 2 {
        return String::new();
    }
    let (min, max) = runs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &r| {
            (lo.min(r), hi.max(r))
        });
    format!(
        ", the median of {} runs (min / median / max {min:.3} / {median:.3} / {max:.3} s; the parts are the median run's)",
        runs.len()
    )
}

/// The compile times and the warm-cache render.
fn compile_text(o: &mut String, k: &CompileReport) {
    use std::fmt::Write as _;
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "compile ({}, scene to pipeline ready in a new `render` process, empty caches, the driver's too: its kernel with max_steps {}, new to every cache): {:.3} s{} (kernel {:?}: the compiler's start-up {:.1} ms, generate + shaderc {:.3} s; pipeline {:.1} ms, driver warm-up with its deferred compile {:.1} ms; {:.3} s of it after the device was open); first render {:.3} s from opening the device",
        k.scene,
        k.max_steps,
        k.cold_s,
        runs_text(k.cold_s, &k.cold_runs_s),
        k.cold_source,
        k.cold_compiler_startup_s * 1e3,
        k.cold_compile_s,
        k.cold_pipeline_s * 1e3,
        k.cold_warmup_s * 1e3,
        k.cold_after_device_s,
        k.cold_render_s
    );
    let _ = writeln!(
        o,
        "second render, a second new process on the same cache folder: scene to pipeline ready {:.3} s{} (key + SPIR-V and scene data from {:?}, checked and validated, {:.3} s; pipeline {:.1} ms from a {} byte pipeline cache; driver warm-up {:.1} ms; {:.3} s of it after the device was open); render {:.3} s from opening the device{}",
        k.warm_s,
        runs_text(k.warm_s, &k.warm_runs_s),
        k.warm_source,
        k.warm_compile_s,
        k.warm_pipeline_s * 1e3,
        k.pipeline_cache_bytes,
        k.warm_warmup_s * 1e3,
        k.warm_after_device_s,
        k.warm_render_s,
        if k.identical {
            ", image identical"
        } else {
            ", IMAGE DIFFERS from the first process's"
        }
    );
}

/// A target's value or bound as the report prints it: whole numbers whole, figures under 1 (the
/// compile times in seconds) to four decimals — a warm ready of 0.0201 s against 0.020 must not
/// read "0.02 (≤ 0.02)" beside MISSED — and the rest (ratios) to two.
fn target_figure(v: f64) -> String {
    if v.fract() == 0.0 && v.abs() < 1e9 {
        format!("{v:.0}")
    } else if v.abs() < 1.0 {
        format!("{v:.4}")
    } else {
        format!("{v:.2}")
    }
}

#[cfg(test)]
mod tests {
    use super::target_figure;

    #[test]
    fn a_target_s_figures_tell_a_miss_from_a_meet() {
        assert_eq!(target_figure(0.0), "0");
        assert_eq!(target_figure(0.0201), "0.0201");
        assert_eq!(target_figure(0.02), "0.0200");
        assert_eq!(target_figure(0.184), "0.1840");
        assert_eq!(target_figure(5.79), "5.79");
        assert_eq!(target_figure(10.0), "10");
    }
}
