//! Robustness: device faults surface as errors naming the tile, a context survives them without
//! leaking, frames too large are refused before any work, and a failed render leaves no file.

use std::time::Duration;

use ash::vk;
use sdfmarch::Precision;
use sdfmarch::codegen::{self, Variant};
use sdfmarch::gpu::{Context, DispatchConfig, FaultInjection, GpuError, GpuOptions, teardown};
use sdfmarch::render::{RenderError, check_frame_fits};
use sdfmarch::scene::Scene;

fn context(timeout: Duration) -> Context {
    Context::new(&GpuOptions {
        validation: true,
        fence_timeout: timeout,
        ..GpuOptions::default()
    })
    .unwrap_or_else(|e| panic!("no Vulkan device: {e}"))
}

fn seed_spirv() -> Vec<u32> {
    let scene = Scene::seed();
    let k = codegen::generate(
        &scene,
        &scene.analyse(),
        Precision::F32,
        Variant::Specialised,
    );
    codegen::compile(&k).unwrap()
}

#[test]
fn device_faults_name_the_tile_and_leave_the_context_clean() {
    let ctx = context(Duration::from_secs(60));
    let kernel = ctx.pipeline(&seed_spirv(), [8, 8]).unwrap();
    // 97×61 in 32×32 tiles: 4×2 tiles, 2 per batch, 4 batches; batch 1 starts at tile 2 (x=64).
    let config = DispatchConfig {
        tile: [32, 32],
        tiles_per_batch: 2,
        in_flight: 2,
        flags: 0,
    };
    let reference = ctx
        .render(&kernel, 97, 61, &config, &mut |_, _| {})
        .unwrap();
    let cases = [
        (
            vk::Result::ERROR_DEVICE_LOST,
            "device lost during tile (x=64, y=0, w=32, h=32)",
        ),
        (
            vk::Result::ERROR_OUT_OF_DEVICE_MEMORY,
            "out of device memory while rendering tile (x=64, y=0, w=32, h=32)",
        ),
        (
            vk::Result::ERROR_OUT_OF_HOST_MEMORY,
            "out of host memory while rendering tile (x=64, y=0, w=32, h=32)",
        ),
        (vk::Result::TIMEOUT, "fence timeout"),
    ];
    for (result, needle) in cases {
        ctx.inject_fault(FaultInjection { batch: 1, result });
        let err = ctx
            .render(&kernel, 97, 61, &config, &mut |_, _| {})
            .unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains(needle), "{result:?}: {msg}");
        assert!(
            msg.contains("tile (x=64, y=0"),
            "{result:?} names no tile: {msg}"
        );
        // The context renders correctly again afterwards.
        let again = ctx
            .render(&kernel, 97, 61, &config, &mut |_, _| {})
            .unwrap();
        assert!(
            again.records == reference.records,
            "{result:?}: the next render differs"
        );
    }
    drop(kernel);
    let report = teardown(ctx);
    assert!(report.is_clean(), "{report}");
}

#[test]
fn a_real_fence_timeout_names_the_tile_and_leaks_nothing() {
    // A 1 µs fence timeout cannot cover rendering a 256×256 tile of the seed scene on any device.
    let ctx = context(Duration::from_micros(1));
    let kernel = ctx.pipeline(&seed_spirv(), [8, 8]).unwrap();
    let err = ctx
        .render(
            &kernel,
            512,
            512,
            &DispatchConfig::default(),
            &mut |_, _| {},
        )
        .unwrap_err();
    assert!(matches!(err, GpuError::FenceTimeout { .. }), "{err}");
    assert!(err.to_string().contains("tile (x=0, y=0"), "{err}");
    drop(kernel);
    let report = teardown(ctx);
    assert!(report.is_clean(), "{report}");
}

#[test]
fn frames_too_large_for_memory_are_refused_with_a_size_that_fits() {
    let err = check_frame_fits(65536, 32768, Some(1 << 30)).unwrap_err();
    let msg = err.to_string();
    assert!(matches!(err, RenderError::FrameTooLarge { .. }), "{msg}");
    assert!(
        msg.contains("65536x32768") && msg.contains("1024 MiB"),
        "{msg}"
    );
    let RenderError::FrameTooLarge { fit_w, fit_h, .. } = err else {
        unreachable!()
    };
    assert!(
        check_frame_fits(fit_w, fit_h, Some(1 << 30)).is_ok(),
        "{fit_w}x{fit_h} should fit"
    );
    assert!(
        check_frame_fits(fit_w + 2, fit_h + 1, Some(1 << 30)).is_err(),
        "the fit is the largest"
    );
    // Each side is floored on its own: the shape is kept to a pixel (96 B a pixel: 4729x2364).
    assert!(
        fit_w.abs_diff(2 * fit_h) <= 1,
        "the fit keeps the shape: {fit_w}x{fit_h}"
    );
    assert!(check_frame_fits(1024, 768, Some(1 << 30)).is_ok());
}

#[test]
fn a_tile_beyond_the_storage_buffer_range_is_refused_with_a_tile_that_fits() {
    let ctx = context(Duration::from_secs(60));
    let range = ctx.info().max_storage_buffer_range;
    // A square tile just over the range.
    let side = ((f64::from(range) / 32.0).sqrt() as u32 + 2).min(65536);
    let config = DispatchConfig {
        tile: [side, side],
        ..DispatchConfig::default()
    };
    match ctx.plan(side, side, [8, 8], &config) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("maxStorageBufferRange")
                    && msg.contains("largest square tile that fits"),
                "{msg}"
            );
        }
        Ok(plan) => panic!(
            "a {side}×{side} tile ({} bytes) was accepted",
            plan.tile_bytes
        ),
    }
    let report = teardown(ctx);
    assert!(report.is_clean(), "{report}");
}

#[test]
fn every_validated_instance_reports_to_the_suite_log() {
    // What scripts/test.sh relies on: a CLI child under SDFMARCH_VALIDATION=1 appends its
    // instance's summary to $SDFMARCH_VALIDATION_LOG, with no problem for a clean render.
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("validation.log");
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_sdfmarch"))
        .args(["render", "--size", "16x12", "--no-cache", "-o", "x.png"])
        .env("SDFMARCH_VALIDATION", "1")
        .env(sdfmarch::gpu::SUITE_LOG_ENV, &log)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&log).unwrap();
    let instances: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("instance "))
        .collect();
    assert_eq!(instances.len(), 1, "{text}");
    assert!(instances[0].contains("problems=0"), "{text}");
    assert!(!text.contains("problem: "), "{text}");
}
