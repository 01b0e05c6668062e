//! The kernel's double-precision sin, cos and pow (GLSL has none) against Rust's f64, run on the
//! Vulkan device through a test kernel that follows the renderer's ABI.

use sdfmarch::codegen::compile_glsl;
use sdfmarch::gpu::{Context, DispatchConfig, GpuOptions, teardown};

const W: u32 = 256;
const H: u32 = 64;

/// Input i of the sweep, computed exactly (integers times powers of two) on both sides:
/// the first half covers [-24, 24], the second half reaches 8e5 (large-argument reduction).
fn input(i: u32) -> f64 {
    if i < W * H / 2 {
        (f64::from(i) - 4096.0) * (3.0 / 512.0)
    } else {
        f64::from(i - W * H / 2) * 97.0
    }
}

fn pow_args(i: u32) -> (f64, f64) {
    (
        f64::from(i % 1024 + 1) * (1.0 / 1024.0),
        f64::from(1 + i % 61) * 0.5,
    )
}

const KERNEL: &str = r#"#version 430
#extension GL_GOOGLE_include_directive : enable
#include "abi.glsl"
#include "dtrig.glsl"
#include "dpow.glsl"
void main() {
    uvec2 local = gl_GlobalInvocationID.xy;
    if (local.x >= pc.tile_size.x || local.y >= pc.tile_size.y) { return; }
    uvec2 p = pc.tile_origin + local;
    uint i = p.y * pc.image_size.x + p.x;
    uint half_n = pc.image_size.x * pc.image_size.y / 2u;
    double x = i < half_n ? (double(int(i)) - 4096.0lf) * (3.0lf / 512.0lf) : double(i - half_n) * 97.0lf;
    double s; double c;
    dsincos(x, s, c);
    uvec2 sb = unpackDouble2x32(s);
    uvec2 cb = unpackDouble2x32(c);
    double bx = double(i % 1024u + 1u) * (1.0lf / 1024.0lf);
    double by = double(1u + i % 61u) * 0.5lf;
    uvec2 pb = unpackDouble2x32(dpow(bx, by));
    PixelRecord r;
    r.rgba = vec4(uintBitsToFloat(sb.x), uintBitsToFloat(sb.y), uintBitsToFloat(cb.x), uintBitsToFloat(cb.y));
    r.t = 0.0;
    r.steps = pb.x;
    r.material = pb.y;
    r.outcome = 0u;
    px[local.y * pc.tile_size.x + local.x] = r;
}
"#;

fn ulps(a: f64, b: f64) -> u64 {
    let key = |v: f64| {
        let i = v.to_bits() as i64;
        if i < 0 { i64::MIN - i } else { i }
    };
    key(a).abs_diff(key(b))
}

#[test]
fn double_sin_cos_and_pow_are_within_two_ulp_of_rust() {
    let spirv = compile_glsl("f64_math_test.comp", KERNEL).expect("the test kernel compiles");
    let ctx = Context::new(&GpuOptions {
        validation: true,
        ..GpuOptions::default()
    })
    .unwrap_or_else(|e| panic!("no Vulkan device: {e}"));
    assert!(
        ctx.info().shader_float64,
        "{} lacks shaderFloat64",
        ctx.info().name
    );
    let kernel = ctx.pipeline(&spirv, [64, 1]).unwrap();
    let out = ctx
        .render(&kernel, W, H, &DispatchConfig::default(), &mut |_, _| {})
        .unwrap();
    let (mut worst_trig, mut worst_pow, mut off) = (0u64, 0u64, 0usize);
    for (i, r) in out.records.iter().enumerate() {
        let i = i as u32;
        let x = input(i);
        let bits = |lo: f32, hi: f32| {
            f64::from_bits(u64::from(lo.to_bits()) | (u64::from(hi.to_bits()) << 32))
        };
        let (s, c) = (bits(r.rgba[0], r.rgba[1]), bits(r.rgba[2], r.rgba[3]));
        let (es, ec) = (x.sin(), x.cos());
        let u = ulps(s, es).max(ulps(c, ec));
        // Near a zero of sin or cos an ulp of the result is tiny; compare there in ulps of 1.
        let abs = (s - es).abs().max((c - ec).abs());
        let u = if abs <= 2.0 * f64::EPSILON {
            u.min(2)
        } else {
            u
        };
        if u > 0 {
            off += 1;
        }
        worst_trig = worst_trig.max(u);
        assert!(
            u <= 2,
            "sin/cos({x:e}): got ({s:e}, {c:e}), Rust ({es:e}, {ec:e}): {u} ulp"
        );
        let (px, py) = pow_args(i);
        let p = f64::from_bits(u64::from(r.steps) | (u64::from(r.material) << 32));
        let ep = px.powf(py);
        // Absolute error in ulps of 1: the specular term adds pow into a sum of order 1.
        let err = (p - ep).abs() / f64::EPSILON;
        worst_pow = worst_pow.max(err.ceil() as u64);
        assert!(
            err <= 2.0,
            "pow({px}, {py}) = {p:e}, Rust {ep:e}: {err:.2} ulp of 1"
        );
    }
    eprintln!(
        "f64 sin/cos: worst {worst_trig} ulp, {off} of {} inputs not exact; pow: worst {worst_pow} ulp of 1",
        W * H
    );
    drop(kernel);
    let report = teardown(ctx);
    assert!(report.is_clean(), "{report}");
}
