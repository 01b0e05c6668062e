//! The probe's table and JSON.

use super::model::*;
use crate::report::common::table::{columns, sci};

/// `name (driver info, version V)` of the probed device.
pub fn device_line(p: &ProbedDevice) -> String {
    let d = &p.device;
    let driver = crate::render::driver_words(&d.driver_name, &d.driver_info);
    format!(
        "{} ({}, version {}; {}, Vulkan {}, subgroup {}, shaderFloat64 {})",
        d.name,
        driver.trim(),
        d.driver_version,
        d.device_type,
        d.api_version,
        d.subgroup_size,
        if p.shader_float64 { "yes" } else { "no" }
    )
}

fn verdict(r: &BuiltinRow) -> String {
    if r.out_of_spec > 0 {
        format!("OUT OF SPEC ({} of {})", r.out_of_spec, r.results)
    } else if r.unbounded == r.results {
        "no bound here".into()
    } else if r.unbounded > 0 {
        format!("ok ({} unbounded)", r.unbounded)
    } else {
        "ok".into()
    }
}

fn builtin_rows(report: &ProbeReport) -> Vec<Vec<String>> {
    let mut rows = vec![
        [
            "builtin",
            "range",
            "results",
            "exact",
            "max |err|",
            "max ULP",
            "mean ULP",
            "spec",
            "worst/bound",
            "verdict",
        ]
        .map(String::from)
        .to_vec(),
    ];
    for r in &report.rows {
        rows.push(vec![
            match r.source {
                Source::Driver => r.builtin.clone(),
                Source::Software => format!("{} (software)", r.builtin),
            },
            r.range.clone(),
            r.results.to_string(),
            format!("{:.1} %", 100.0 * r.exact as f64 / r.results.max(1) as f64),
            sci(r.max_abs),
            format!("{:.2}", r.max_ulps),
            format!("{:.3}", r.mean_ulps),
            r.spec.clone(),
            r.worst_share_of_bound
                .map(|s| format!("{s:.2e}"))
                .unwrap_or_else(|| "-".into()),
            verdict(r),
        ]);
    }
    rows
}

/// The printed report: the device, one row per builtin and range, contraction, subnormals,
/// the loop limiter and what is out of spec.
pub fn table(report: &ProbeReport) -> String {
    let mut out = format!("probe of {}\n\n", device_line(&report.device));
    out.push_str(
        "builtins against f64 on the host (ULP: the specification's ulp of the exact value; \
         worst/bound: the largest error as a share of the spec's bound at its input)\n",
    );
    out.push_str(&columns(&builtin_rows(report)));
    let c = &report.contraction;
    out.push_str(&format!(
        "\nfused multiply-add (a * b + c where one rounding and two differ, {} inputs): precise \
         (NoContraction) {}; plain fused on {}; fma() fused on {}\n",
        c.inputs,
        if c.precise_holds() {
            "rounded twice on every input (as required)".to_string()
        } else {
            format!(
                "FUSED on {} and neither rounding on {} (NoContraction broken)",
                c.precise_fused, c.neither
            )
        },
        c.plain_fused,
        c.fma_fused
    ));
    let d = &report.denormals;
    out.push_str(&format!(
        "subnormals: {} ({} of {} products kept, {} flushed; x * 1 kept {}); the spec allows \
         either by default\n",
        d.verdict(),
        d.products_kept,
        d.inputs,
        d.products_flushed,
        d.operands_kept
    ));
    out.push_str(&match report.loop_limit {
        Some(n) => format!(
            "loop limiter: loops end after {n} iterations (a kernel whose loops need more is \
             cut short; the kernel marks those pixels 'loop limit')\n"
        ),
        None => format!(
            "loop limiter: none (a loop of {} iterations ran to its end)\n",
            report.loop_probe_iterations
        ),
    });
    let bad = report.out_of_spec();
    if bad.is_empty() {
        out.push_str("\nevery measured builtin is within the specification\n");
    } else {
        out.push('\n');
        for line in &bad {
            out.push_str(&format!("OUT OF SPEC: {line}\n"));
        }
    }
    out
}

/// The report as pretty JSON.
pub fn to_json(report: &ProbeReport) -> String {
    crate::report::common::schema::to_json(crate::report::common::schema::names::PROBE, report)
        .unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
}
