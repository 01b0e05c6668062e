//! Running the probe kernel on a device and measuring its results against f64.

use crate::render::{Context, DispatchConfig, PROBE_ITERATIONS, source_kernel};

use super::cases::{self, Group, Lane, Op};
use super::model::*;
use super::spec::{Bound, ulps_of};

/// The probe kernel (`shaders/test/builtin_probe.comp`, also compiled by the build).
const PROBE_SOURCE: &str = include_str!("../../../shaders/test/builtin_probe.comp");

/// Width of a probe dispatch (the inputs are laid out in rows of this many).
const ROW: u32 = 64;

/// The device's results of `op` at `inputs`, one rgba per input.
fn dispatch(ctx: &Context, op: Op, inputs: &[[f32; 4]]) -> Result<Vec<[f32; 4]>> {
    let fail = |message: String| ProbeError::Device {
        device: ctx.info().name.clone(),
        message,
    };
    // Pad to whole rows; the padding repeats the first input.
    let rows = (inputs.len() as u32).div_ceil(ROW).max(1);
    let mut data = Vec::with_capacity((rows * ROW) as usize * 16);
    for i in 0..(rows * ROW) as usize {
        let v = inputs.get(i).copied().unwrap_or(inputs[0]);
        for c in v {
            data.extend_from_slice(&c.to_bits().to_le_bytes());
        }
    }
    let (kernel, _, _) = source_kernel(ctx, "builtin_probe.comp", PROBE_SOURCE, &[data], [ROW, 1])
        .map_err(|e| fail(format!("the probe kernel: {e}")))?;
    let config = DispatchConfig {
        tile: [ROW, rows],
        tiles_per_batch: 1,
        in_flight: 1,
        flags: op as u32,
    };
    let out = ctx
        .render(&kernel, ROW, rows, &config, &mut |_, _| {})
        .map_err(|e| fail(format!("the probe dispatch: {e}")))?;
    Ok(out
        .records
        .iter()
        .take(inputs.len())
        .map(|r| r.rgba)
        .collect())
}

/// Measures the lanes of one builtin (several for `normalize`, one per component) over a
/// group's results.
fn measure(group: &Group, lanes: &[&Lane], results: &[[f32; 4]]) -> BuiltinRow {
    let first = lanes[0];
    let mut row = BuiltinRow {
        builtin: first.builtin.to_string(),
        source: first.source,
        range: group.range.to_string(),
        results: 0,
        exact: 0,
        max_abs: 0.0,
        max_ulps: 0.0,
        mean_ulps: 0.0,
        worst_input: Vec::new(),
        worst_result: 0.0,
        worst_exact: 0.0,
        spec: first.spec.to_string(),
        bound_at_worst: None,
        out_of_spec: 0,
        unbounded: 0,
        worst_share_of_bound: None,
    };
    let mut sum = 0.0;
    for (input, out) in group.inputs.iter().zip(results) {
        let v = input.map(f64::from);
        for lane in lanes {
            let exact = (lane.exact)(&v);
            let got = out[lane.channel];
            // A non-finite result counts as the largest error (f64::MAX: JSON has no infinity).
            let err = if got.is_finite() {
                (f64::from(got) - exact).abs()
            } else {
                f64::MAX
            };
            let ulps = ulps_of(err, exact);
            row.results += 1;
            if got == exact as f32 {
                row.exact += 1;
            }
            sum += ulps.min(1e30);
            row.max_abs = row.max_abs.max(err);
            let bound = (lane.bound)(&v);
            match bound.allowed(exact) {
                Some(allowed) => {
                    let share = err / allowed;
                    if share > 1.0 {
                        row.out_of_spec += 1;
                    }
                    let worst = row.worst_share_of_bound.unwrap_or(0.0).max(share);
                    row.worst_share_of_bound = Some(worst);
                }
                None => row.unbounded += 1,
            }
            if ulps > row.max_ulps || row.worst_input.is_empty() {
                row.max_ulps = ulps;
                row.worst_input = input[..arity(group.op)].to_vec();
                row.worst_result = got;
                row.worst_exact = exact;
                row.bound_at_worst = (bound != Bound::None).then_some(bound);
            }
        }
    }
    row.mean_ulps = sum / row.results.max(1) as f64;
    row
}

/// How many of an input's components an operation reads.
fn arity(op: Op) -> usize {
    match op {
        Op::Pow | Op::Div | Op::Denormal => 2,
        Op::Normalize | Op::Contract => 3,
        _ => 1,
    }
}

fn contraction(ctx: &Context) -> Result<Contraction> {
    let inputs = cases::contraction_inputs();
    let results = dispatch(ctx, Op::Contract, &inputs)?;
    let mut c = Contraction {
        inputs: inputs.len(),
        precise_fused: 0,
        plain_fused: 0,
        fma_fused: 0,
        neither: 0,
    };
    for (v, r) in inputs.iter().zip(&results) {
        let (two, one) = (v[0] * v[1] + v[2], v[0].mul_add(v[1], v[2]));
        if r[0] == one {
            c.precise_fused += 1;
        } else if r[0] != two {
            c.neither += 1;
        }
        if r[1] == one {
            c.plain_fused += 1;
        }
        if r[2] == one {
            c.fma_fused += 1;
        }
    }
    Ok(c)
}

fn denormals(ctx: &Context) -> Result<Denormals> {
    let inputs = cases::denormal_inputs();
    let results = dispatch(ctx, Op::Denormal, &inputs)?;
    let mut d = Denormals {
        inputs: inputs.len(),
        products_kept: 0,
        products_flushed: 0,
        operands_kept: 0,
    };
    for (v, r) in inputs.iter().zip(&results) {
        if r[0] == v[0] * v[1] {
            d.products_kept += 1;
        } else if r[0] == 0.0 {
            d.products_flushed += 1;
        }
        if r[1] == v[0] {
            d.operands_kept += 1;
        }
    }
    Ok(d)
}

/// Measures every builtin the kernels use on the context's device, the contraction of `a * b +
/// c`, subnormals and the loop limiter. `progress` hears of each step.
pub fn probe(ctx: &Context, progress: &mut dyn FnMut(&str)) -> Result<ProbeReport> {
    let info = ctx.info();
    let mut rows = Vec::new();
    for group in cases::groups() {
        progress(&format!("{:?} on {}", group.op, group.range));
        let results = dispatch(ctx, group.op, &group.inputs)?;
        // One row per builtin and source: lanes of the same builtin (normalize's components)
        // are measured together.
        let mut done: Vec<(&str, Source)> = Vec::new();
        for lane in &group.lanes {
            let key = (lane.builtin, lane.source);
            if done.contains(&key) {
                continue;
            }
            done.push(key);
            let same: Vec<&Lane> = group
                .lanes
                .iter()
                .filter(|l| (l.builtin, l.source) == key)
                .collect();
            rows.push(measure(&group, &same, &results));
        }
    }
    // Driver builtins first, then the kernel's software versions, each in measuring order.
    rows.sort_by_key(|r| r.source == Source::Software);
    progress("contraction and subnormals");
    let contraction = contraction(ctx)?;
    let denormals = denormals(ctx)?;
    progress("loop limiter");
    let loop_limit = ctx.loop_limit().map_err(|e| ProbeError::Device {
        device: info.name.clone(),
        message: format!("the loop-limit probe: {e}"),
    })?;
    Ok(ProbeReport {
        device: ProbedDevice {
            name: info.name.clone(),
            device_type: info.device_type.clone(),
            driver: info.driver_name.clone(),
            driver_info: info.driver_info.clone(),
            driver_version: info.driver_version.clone(),
            api_version: info.api_version.clone(),
            device_uuid: info.device_uuid.clone(),
            subgroup_size: info.subgroup_size,
            shader_float64: info.shader_float64,
        },
        rows,
        contraction,
        denormals,
        loop_limit,
        loop_probe_iterations: PROBE_ITERATIONS,
    })
}
