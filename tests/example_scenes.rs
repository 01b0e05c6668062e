//! Every example scene renders with finite pixels in f32 and f64, and the two precisions agree.

use sdfmarch::frame::diff::diff;
use sdfmarch::{Precision, cpu};

mod common;

/// Interior tolerance (max abs per linear RGB channel) between f32 and f64 renders. Measured at
/// 81×61 (2026-12): largest interior difference 4.0e-4 (repeat.ron, where the repetition's floor()
/// and the 3D checker amplify f32 rounding), 3.3e-4 (warps.ron), ≤ 1.4e-4 elsewhere; depth ≤ 42
/// ulps; no flips. 2e-3 leaves 5× head-room for other CPUs' libm.
const F32_F64_TOLERANCE: f32 = 2e-3;
/// Share of pixels allowed to flip (hit/miss or material) between f32 and f64 (measured: 0).
const MAX_FLIP_PERCENT: f64 = 0.5;

#[test]
fn examples_render_finite_and_f32_agrees_with_f64() {
    let (w, h) = (81, 61);
    for (name, scene) in common::example_scenes() {
        let f32_frame = cpu::render(&scene, w, h, Precision::F32, &|_| {});
        let f64_frame = cpu::render(&scene, w, h, Precision::F64, &|_| {});
        assert_eq!(
            f32_frame.non_finite_count(),
            0,
            "{name}: f32 render has NaN/Inf pixels"
        );
        assert_eq!(
            f64_frame.non_finite_count(),
            0,
            "{name}: f64 render has NaN/Inf pixels"
        );
        let d = diff(&f64_frame, &f32_frame, F32_F64_TOLERANCE).unwrap();
        eprintln!("{name}: {}", d.summary());
        let ok = d.interior_differ == 0
            && d.percent(d.flips) <= MAX_FLIP_PERCENT
            && d.flips_off_edge == 0;
        if !ok {
            let files = common::write_failure_images(
                &format!("f32-vs-f64-{name}"),
                &f64_frame,
                &f32_frame,
                scene.exposure as f32,
            );
            panic!(
                "{name}: f32 and f64 disagree: {}\nimages: {files}",
                d.summary()
            );
        }
    }
}
