//! Tests of the Vulkan backend (`sdfmarch::gpu`) with the test kernel
//! `shaders/test/test_pattern.comp`, on whatever Vulkan driver the machine has (lavapipe on the
//! project's machines). Without a Vulkan driver these tests fail, with the install hint.

use std::sync::Arc;

use sdfmarch::abi::*;
use sdfmarch::frame::stream::{Assembler, Collect};
use sdfmarch::gpu::*;

const TEST_PATTERN: &str = include_str!("../shaders/test/test_pattern.comp");

fn spirv() -> Vec<u32> {
    sdfmarch::codegen::compile_glsl("test_pattern.comp", TEST_PATTERN)
        .unwrap_or_else(|e| panic!("{e}"))
}

/// A context, or a loud failure that says how to install a driver.
fn context(validation: bool) -> Context {
    let options = GpuOptions {
        validation,
        ..GpuOptions::default()
    };
    Context::new(&options).unwrap_or_else(|e| {
        panic!(
            "the GPU backend tests need a Vulkan driver (and, with validation, \
             VK_LAYER_KHRONOS_validation): {e}"
        )
    })
}

fn expected(x: u32, y: u32) -> PixelRecord {
    PixelRecord {
        rgba: [x as f32, y as f32, ((x * y) % 7) as f32, 1.0],
        t: (x + y * 1000) as f32,
        steps: x ^ y,
        material: y,
        outcome: (x + y) % 3,
        normal: [x as f32 * 0.5, -(y as f32), 0.25],
        pad: 0.0,
    }
}

fn check_pattern(r: &GpuRender, what: &str) {
    assert_eq!(r.records.len(), (r.width * r.height) as usize, "{what}");
    for y in 0..r.height {
        for x in 0..r.width {
            let got = r.records[(y * r.width + x) as usize];
            assert_eq!(got, expected(x, y), "{what}: pixel ({x}, {y})");
        }
    }
}

fn assert_clean(report: TeardownReport) {
    assert!(report.is_clean(), "teardown not clean: {report}");
}

#[test]
fn pattern_is_exact_at_odd_sizes_tiles_and_workgroups() {
    let ctx = context(true);
    let spirv = spirv();
    let sizes = [(97, 61), (27, 51), (1, 1)];
    let tiles = [[4096, 4096], [16, 16], [13, 7]];
    let workgroups = [[1, 1], [8, 8], [32, 8], [64, 1]];
    for wg in workgroups {
        let kernel = ctx.pipeline(&spirv, wg).unwrap();
        assert_eq!(kernel.workgroup(), wg);
        for (w, h) in sizes {
            for (ti, tile) in tiles.into_iter().enumerate() {
                let config = DispatchConfig {
                    tile,
                    tiles_per_batch: 1 + ti as u32 * 2,
                    in_flight: 2,
                    flags: 0,
                };
                let mut calls = Vec::new();
                let r = ctx
                    .render(&kernel, w, h, &config, &mut |done, total| {
                        calls.push((done, total))
                    })
                    .unwrap();
                let what = format!("{w}×{h}, tile {tile:?}, workgroup {wg:?}");
                check_pattern(&r, &what);
                let plan = ctx.plan(w, h, wg, &config).unwrap();
                assert_eq!(r.plan, plan, "{what}");
                assert_eq!(r.timing.tiles, plan.tiles, "{what}");
                assert_eq!(r.timing.batches, plan.batches, "{what}");
                assert_eq!(calls.len(), plan.batches, "{what}");
                assert_eq!(calls.last(), Some(&(plan.tiles, plan.tiles)), "{what}");
                assert!(calls.windows(2).all(|p| p[0].0 < p[1].0), "{what}");
                if ctx.info().timestamps {
                    let t = r.timing.tile_ns.as_ref().expect("tile times");
                    assert_eq!(t.len(), plan.tiles, "{what}");
                    assert!(t.iter().all(|&ns| ns >= 0.0), "{what}");
                    assert!(r.timing.gpu_sum_ns.unwrap() > 0.0, "{what}: {:?}", r.timing);
                    assert!(
                        r.timing.gpu_span_ns.unwrap() > 0.0,
                        "{what}: {:?}",
                        r.timing
                    );
                } else {
                    assert!(r.timing.tile_ns.is_none() && r.timing.gpu_sum_ns.is_none());
                }
            }
        }
    }
    // Four pipelines, one per workgroup, reused across all renders.
    assert_eq!(ctx.kernel_count(), 4);
    assert_clean(teardown(ctx));
}

#[test]
fn lavapipe_has_timestamps_and_reports_device_facts() {
    let devices = list_devices().unwrap_or_else(|e| panic!("the GPU tests need Vulkan: {e}"));
    assert!(!devices.is_empty());
    for (i, d) in devices.iter().enumerate() {
        assert_eq!(d.index, i);
        assert!(!d.name.is_empty());
        assert_eq!(d.device_uuid.len(), 36, "{}", d.device_uuid);
        assert_eq!(d.device_uuid.matches('-').count(), 4);
        assert!(d.max_compute_work_group_invocations >= 128);
        assert!(d.api_version.starts_with("1."));
        serde_json::to_string(d).unwrap();
    }
    // The messenger records (at least the layer's own status message).
    let ctx = context(true);
    assert!(!ctx.validation_messages().is_empty());
    assert_clean(teardown(ctx));
    let ctx = context(false);
    assert!(ctx.validation_messages().is_empty());
    let info = ctx.info().clone();
    if info.driver_name == "llvmpipe" {
        assert!(
            info.timestamps && info.timestamp_period_ns > 0.0,
            "{info:?}"
        );
        assert!(info.shader_float64);
        assert!(ctx.enabled_features().shader_float64);
        assert!(info.subgroup_size > 0);
    }
    assert_clean(teardown(ctx));
}

#[test]
fn invalid_workgroups_are_refused_before_creating_anything() {
    let ctx = context(false);
    let live = ctx.live_objects();
    let spirv = spirv();
    let info = ctx.info().clone();
    let before = live.total_created();

    let err = ctx.pipeline(&spirv, [0, 8]).unwrap_err();
    assert!(
        matches!(
            err,
            GpuError::InvalidWorkgroup {
                workgroup: [0, 8],
                ..
            }
        ),
        "{err}"
    );
    assert!(err.to_string().contains("at least 1"), "{err}");

    let too_wide = [info.max_compute_work_group_size[0] + 1, 1];
    let err = ctx.pipeline(&spirv, too_wide).unwrap_err();
    assert!(matches!(err, GpuError::InvalidWorkgroup { .. }), "{err}");
    assert!(
        err.to_string()
            .contains(&info.max_compute_work_group_size[0].to_string()),
        "{err}"
    );

    // Within the per-axis limits but beyond maxComputeWorkGroupInvocations.
    let inv = info.max_compute_work_group_invocations;
    let x = info.max_compute_work_group_size[0].min(inv).min(64);
    let y = inv / x + 1;
    assert!(y <= info.max_compute_work_group_size[1], "{info:?}");
    let err = ctx.pipeline(&spirv, [x, y]).unwrap_err();
    assert!(matches!(err, GpuError::InvalidWorkgroup { .. }), "{err}");
    let msg = err.to_string();
    assert!(
        msg.contains("maxComputeWorkGroupInvocations") && msg.contains(&inv.to_string()),
        "{msg}"
    );

    let err = ctx.pipeline(&[0x0723_0203, 0, 0], [8, 8]).unwrap_err();
    assert!(matches!(err, GpuError::InvalidKernel(_)), "{err}");

    assert_eq!(
        live.total_created(),
        before,
        "nothing may be created: {live:?}"
    );
    assert_clean(teardown(ctx));
}

#[test]
fn invalid_tiles_and_dispatches_are_refused_before_any_work() {
    let ctx = context(true);
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let live = ctx.live_objects();
    let before = live.total_created();
    let mut called = false;
    let mut progress = |_: usize, _: usize| called = true;
    for tile in [[0, 16], [16, 0], [0, 0]] {
        let config = DispatchConfig {
            tile,
            ..DispatchConfig::default()
        };
        let err = ctx
            .render(&kernel, 64, 64, &config, &mut progress)
            .unwrap_err();
        assert!(matches!(err, GpuError::InvalidTile { .. }), "{err}");
    }
    for config in [
        DispatchConfig {
            tiles_per_batch: 0,
            ..DispatchConfig::default()
        },
        DispatchConfig {
            in_flight: 0,
            ..DispatchConfig::default()
        },
    ] {
        let err = ctx
            .render(&kernel, 64, 64, &config, &mut progress)
            .unwrap_err();
        assert!(matches!(err, GpuError::InvalidDispatch(_)), "{err}");
    }
    let err = ctx
        .render(&kernel, 0, 5, &DispatchConfig::default(), &mut progress)
        .unwrap_err();
    assert!(matches!(err, GpuError::InvalidDispatch(_)), "{err}");
    assert!(!called);
    assert_eq!(
        live.total_created(),
        before,
        "nothing may be created: {live:?}"
    );

    // A kernel of another context is refused too.
    let other = context(false);
    let err = other
        .render(&kernel, 8, 8, &DispatchConfig::default(), &mut |_, _| {})
        .unwrap_err();
    assert!(matches!(err, GpuError::ForeignKernel), "{err}");
    assert_clean(teardown(other));

    drop(kernel);
    assert_clean(teardown(ctx));
}

#[test]
fn a_selector_that_matches_nothing_names_the_devices() {
    let devices = list_devices().unwrap_or_else(|e| panic!("the GPU tests need Vulkan: {e}"));
    for selector in [
        DeviceSelector::Name("no-such-device-xyz".into()),
        DeviceSelector::Index(devices.len() + 7),
    ] {
        let options = GpuOptions {
            device: Some(selector.clone()),
            ..GpuOptions::default()
        };
        let err = Context::new(&options).unwrap_err();
        assert!(matches!(err, GpuError::NoMatchingDevice { .. }), "{err}");
        let msg = err.to_string();
        for d in &devices {
            assert!(msg.contains(&format!("{}: {}", d.index, d.name)), "{msg}");
        }
    }
    // Selecting by index and by a case-swapped part of the name both work.
    let name = devices[0]
        .name
        .split_whitespace()
        .next()
        .unwrap()
        .to_uppercase();
    for s in ["0".to_string(), name] {
        let selector: DeviceSelector = s.parse().unwrap();
        let options = GpuOptions {
            device: Some(selector.clone()),
            ..GpuOptions::default()
        };
        let ctx = Context::new(&options).unwrap();
        assert!(
            selector.matches(ctx.info()),
            "{selector} vs {}",
            ctx.info().name
        );
        assert_clean(teardown(ctx));
    }
    assert_eq!("3".parse::<DeviceSelector>(), Ok(DeviceSelector::Index(3)));
    assert_eq!(
        "llvm".parse::<DeviceSelector>(),
        Ok(DeviceSelector::Name("llvm".into()))
    );
    assert!("  ".parse::<DeviceSelector>().is_err());
}

#[test]
fn device_memory_is_bounded_by_the_tiles_in_flight() {
    let full_frame = 16384u64 * 16384 * PIXEL_RECORD_BYTES;
    let config = DispatchConfig::default();
    // The pure plan, with the worst limits Vulkan allows.
    let plan = plan_tiles(16384, 16384, [8, 8], &config, &PlanLimits::VULKAN_MINIMUM).unwrap();
    assert_eq!(plan.tiles, 64 * 64);
    assert_eq!(
        plan.max_device_bytes(),
        u64::from(config.in_flight) * u64::from(config.tiles_per_batch) * 256 * 256 * 48
    );
    assert!(plan.max_device_bytes() <= 24 << 20);
    assert!(plan.max_device_bytes() * 100 < full_frame);

    // The same on this device, and the dispatcher really allocates what the plan says.
    let ctx = context(false);
    let bytes = max_device_bytes(16384, 16384, [8, 8], &config, &ctx.plan_limits()).unwrap();
    assert!(bytes <= 32 << 20 && bytes * 100 < full_frame, "{bytes}");
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let config = DispatchConfig {
        tile: [64, 32],
        tiles_per_batch: 3,
        in_flight: 2,
        flags: 0,
    };
    let r = ctx
        .render(&kernel, 300, 200, &config, &mut |_, _| {})
        .unwrap();
    check_pattern(&r, "300×200");
    let stats = ctx.memory_stats();
    assert_eq!(
        stats.peak_buffer_bytes,
        r.plan.max_device_bytes(),
        "{stats:?}"
    );
    assert_eq!(stats.largest_buffer_bytes, r.plan.slot_bytes);
    assert!(
        stats.largest_memory_block_bytes < 2 * r.plan.slot_bytes,
        "{stats:?}"
    );
    // The ring's buffers are kept for the next render, until released.
    assert_eq!(stats.live_buffer_bytes, r.plan.max_device_bytes());
    assert_eq!(ctx.release_buffers(), r.plan.max_device_bytes());
    assert_eq!(ctx.memory_stats().live_buffer_bytes, 0);
    drop(kernel);
    assert_clean(teardown(ctx));
}

#[test]
fn pipelines_are_cached_in_memory_and_on_disk() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pipelines.bin");
    let ctx = context(false);
    let spirv = spirv();
    let a = ctx.pipeline(&spirv, [8, 8]).unwrap();
    let b = ctx.pipeline(&spirv, [8, 8]).unwrap();
    assert!(Arc::ptr_eq(&a, &b));
    let c = ctx.pipeline(&spirv, [16, 4]).unwrap();
    assert!(!Arc::ptr_eq(&a, &c));
    assert!(a.creation_time().as_nanos() > 0);
    assert_eq!(ctx.pipeline_cache_loaded_bytes(), 0);
    let (saved, written) = ctx.save_pipeline_cache(&path).unwrap();
    assert!(saved >= 32 && written);
    // The same data again: the file is left as it is (the same inode: no temporary renamed
    // over it).
    let inode = |p: &std::path::Path| std::os::unix::fs::MetadataExt::ino(&p.metadata().unwrap());
    let before = inode(&path);
    assert_eq!(ctx.save_pipeline_cache(&path).unwrap(), (saved, false));
    assert_eq!(inode(&path), before);
    // Another file is written.
    let other = dir.path().join("other.bin");
    assert_eq!(ctx.save_pipeline_cache(&other).unwrap(), (saved, true));
    drop((a, b, c));
    assert_clean(teardown(ctx));

    let options = GpuOptions {
        pipeline_cache_path: Some(path.clone()),
        ..GpuOptions::default()
    };
    let ctx = Context::new(&options).unwrap();
    assert_eq!(ctx.pipeline_cache_loaded_bytes(), saved);
    assert_eq!(ctx.pipeline_cache_rejected(), None);
    let k = ctx.pipeline(&spirv, [8, 8]).unwrap();
    let r = ctx
        .render(&k, 5, 3, &DispatchConfig::default(), &mut |_, _| {})
        .unwrap();
    check_pattern(&r, "cached pipeline");
    drop(k);
    assert_clean(teardown(ctx));

    std::fs::write(
        &path,
        b"not a pipeline cache at all, but long enough to have a header",
    )
    .unwrap();
    let ctx = Context::new(&options).unwrap();
    assert_eq!(ctx.pipeline_cache_loaded_bytes(), 0);
    assert!(ctx.pipeline_cache_rejected().is_some());
    assert_clean(teardown(ctx));
}

#[test]
fn timing_of_1024x768() {
    let ctx = context(false);
    let kernel = ctx.pipeline(&spirv(), [16, 16]).unwrap();
    eprintln!(
        "device: {} ({}), pipeline creation {:?}",
        ctx.info().name,
        ctx.info().driver_info,
        kernel.creation_time()
    );
    let mut walls = Vec::new();
    for tile in [[1024, 768], [256, 256], [64, 64], [32, 32]] {
        let config = DispatchConfig {
            tile,
            tiles_per_batch: 8,
            in_flight: 2,
            flags: 0,
        };
        let mut best: Option<GpuRender> = None;
        for _ in 0..3 {
            let r = ctx
                .render(&kernel, 1024, 768, &config, &mut |_, _| {})
                .unwrap();
            if best.as_ref().is_none_or(|b| r.timing.wall < b.timing.wall) {
                best = Some(r);
            }
        }
        let r = best.unwrap();
        check_pattern(&r, &format!("1024×768 tile {tile:?}"));
        let t = &r.timing;
        eprintln!(
            "1024×768 tile {}×{}: {} tiles, {} batches, wall {:?} (setup {:?}, fence wait {:?}, \
             readback {:?}), GPU sum {:.3} ms, span {:.3} ms",
            tile[0],
            tile[1],
            t.tiles,
            t.batches,
            t.wall,
            t.setup,
            t.fence_wait,
            t.readback,
            t.gpu_sum_ns.unwrap_or(f64::NAN) / 1e6,
            t.gpu_span_ns.unwrap_or(f64::NAN) / 1e6
        );
        if ctx.info().timestamps {
            assert!(t.gpu_sum_ns.unwrap() > 0.0 && t.gpu_span_ns.unwrap() > 0.0);
        }
        walls.push((t.tiles, t.wall));
    }
    // Host wall time per extra tile, 256×256 tiles against 32×32 tiles.
    let (n0, w0) = walls[1];
    let (n1, w1) = walls[3];
    eprintln!(
        "per-tile overhead ≈ {:.1} µs (wall)",
        (w1.as_secs_f64() - w0.as_secs_f64()) * 1e6 / (n1 - n0) as f64
    );
    drop(kernel);
    assert_clean(teardown(ctx));
}

/// Every Vulkan object the backend creates carries a debug name (`VK_EXT_debug_utils`, which
/// the loader has wherever the validation layer is installed): the device, its queue, and each
/// buffer, pipeline, layout, pool, fence and query pool of a render. The instance, messenger
/// and allocator are not device objects; allocations are memory, named through their buffer.
#[test]
fn every_vulkan_object_has_a_debug_name() {
    let ctx = context(true);
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let config = DispatchConfig {
        tile: [16, 16],
        tiles_per_batch: 1,
        in_flight: 2,
        flags: 0,
    };
    let r = ctx
        .render(&kernel, 33, 17, &config, &mut |_, _| {})
        .unwrap();
    check_pattern(&r, "33×17");
    let live = ctx.live_objects();
    let not_named = [
        ObjectKind::Instance,
        ObjectKind::DebugMessenger,
        ObjectKind::Allocator,
        ObjectKind::Allocation,
    ];
    let objects: i64 = ObjectKind::ALL
        .iter()
        .filter(|k| !not_named.contains(k))
        .map(|&k| live.created(k))
        .sum();
    // The queue is named too; it is not counted as created (the device owns it).
    assert_eq!(
        live.named(),
        objects + 1,
        "named objects against objects created (+ the queue): {live:?}"
    );
    assert!(objects >= 8, "{live:?}");
    drop(kernel);
    assert_clean(teardown(ctx));
}

/// Buffers and device memory allocations created so far.
fn allocations(live: &LiveObjects) -> (i64, i64) {
    (
        live.created(ObjectKind::Buffer),
        live.created(ObjectKind::Allocation),
    )
}

#[test]
fn read_back_buffers_are_reused_across_renders_and_freed_with_the_context() {
    let ctx = context(true);
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let live = ctx.live_objects();
    let small = DispatchConfig {
        tile: [16, 16],
        tiles_per_batch: 2,
        in_flight: 2,
        flags: 0,
    };
    let (w, h) = (41, 37);
    let first = ctx.render(&kernel, w, h, &small, &mut |_, _| {}).unwrap();
    check_pattern(&first, "first");
    let after_first = allocations(&live);
    let slot = first.plan.slot_bytes;
    assert_eq!(ctx.pooled_buffers(), (2, 2 * slot));

    // The same size again, as records, as a frame and as a stream: no new buffer.
    let again = ctx.render(&kernel, w, h, &small, &mut |_, _| {}).unwrap();
    check_pattern(&again, "again");
    let frame = ctx
        .render_frame(&kernel, w, h, &small, &mut |_, _| {})
        .unwrap();
    assert!(
        frame.frame == first.to_frame(),
        "render_frame differs from to_frame"
    );
    let mut collect = Collect::new(w, h);
    ctx.render_stream(
        &kernel,
        w,
        h,
        0..h,
        &small,
        &mut Assembler::new(w, 0..h, &mut collect),
        &mut |_, _| {},
    )
    .unwrap();
    assert!(collect.into_frame() == frame.frame, "the stream differs");
    // A smaller image fits in the same buffers.
    let tiny = ctx.render(&kernel, 5, 3, &small, &mut |_, _| {}).unwrap();
    check_pattern(&tiny, "tiny");
    assert_eq!(allocations(&live), after_first, "{live:?}");
    assert_eq!(ctx.pooled_buffers(), (2, 2 * slot));

    // A larger tile needs larger buffers: the pool grows to them (the small ones are freed),
    // and the small tile then renders in them.
    let large = DispatchConfig {
        tile: [32, 32],
        ..small
    };
    let big = ctx.render(&kernel, w, h, &large, &mut |_, _| {}).unwrap();
    check_pattern(&big, "large tiles");
    assert_eq!(allocations(&live).0, after_first.0 + 2, "{live:?}");
    let grown = allocations(&live);
    assert_eq!(ctx.pooled_buffers(), (2, 2 * big.plan.slot_bytes));
    check_pattern(
        &ctx.render(&kernel, w, h, &small, &mut |_, _| {}).unwrap(),
        "small tiles in large buffers",
    );
    assert_eq!(allocations(&live), grown, "{live:?}");

    // A failed render frees the buffers it took (both slots were in flight when batch 0's
    // wait failed) instead of keeping them; the next render allocates its own.
    ctx.inject_fault(FaultInjection {
        batch: 0,
        result: ash::vk::Result::ERROR_DEVICE_LOST,
    });
    ctx.render(&kernel, w, h, &small, &mut |_, _| {})
        .unwrap_err();
    assert_eq!(ctx.pooled_buffers(), (0, 0));
    check_pattern(
        &ctx.render(&kernel, w, h, &small, &mut |_, _| {}).unwrap(),
        "after a failure",
    );
    assert_eq!(allocations(&live).0, grown.0 + 2, "{live:?}");

    // Released, the memory is gone until the next render takes its own again.
    assert!(ctx.release_buffers() >= 2 * slot);
    assert_eq!(ctx.pooled_buffers(), (0, 0));
    assert_eq!(ctx.memory_stats().live_buffer_bytes, 0);
    check_pattern(
        &ctx.render(&kernel, w, h, &small, &mut |_, _| {}).unwrap(),
        "after release",
    );
    assert_eq!(ctx.pooled_buffers(), (2, 2 * slot));
    // Torn down with buffers still pooled: every one destroyed and freed, validation clean.
    drop(kernel);
    assert_clean(teardown(ctx));
}

#[test]
fn renders_at_once_on_one_context_share_its_buffers() {
    let ctx = context(true);
    let kernel = ctx.pipeline(&spirv(), [8, 8]).unwrap();
    let config = DispatchConfig {
        tile: [16, 16],
        tiles_per_batch: 1,
        in_flight: 2,
        flags: 0,
    };
    std::thread::scope(|s| {
        for t in 0..3u32 {
            let (ctx, kernel) = (&ctx, &kernel);
            s.spawn(move || {
                for _ in 0..4 {
                    let r = ctx
                        .render(kernel, 30 + t, 20, &config, &mut |_, _| {})
                        .unwrap();
                    check_pattern(&r, &format!("thread {t}"));
                }
            });
        }
    });
    // Each render took two buffers; at most four are kept, every other one was freed.
    let (kept, _) = ctx.pooled_buffers();
    assert!((2..=4).contains(&kept), "{kept} buffers kept");
    let live = ctx.live_objects();
    assert_eq!(live.live(ObjectKind::Buffer), kept as i64, "{live:?}");
    drop(kernel);
    assert_clean(teardown(ctx));
}

/// A kernel writing colour records (the test pattern with `SDF_COLOUR_RECORD`): the host reads
/// the layout from its SPIR-V, decodes frames without surface channels, whole or streamed, and
/// refuses to hand out its records as PixelRecords; a record of a size the ABI does not define
/// is refused when the pipeline is made.
#[test]
fn a_colour_record_kernel_is_read_by_its_stride_and_decoded_into_colour_only_frames() {
    let ctx = context(true);
    let source = sdfmarch::codegen::source_with_record_layout(TEST_PATTERN, RecordLayout::Colour);
    let words = sdfmarch::codegen::compile_glsl("test_pattern.comp", &source).unwrap();
    let kernel = ctx.pipeline(&words, [8, 8]).unwrap();
    assert_eq!(kernel.record_layout(), RecordLayout::Colour);
    assert_eq!(
        ctx.pipeline(&spirv(), [8, 8]).unwrap().record_layout(),
        RecordLayout::Full
    );
    let config = DispatchConfig {
        tile: [16, 8],
        tiles_per_batch: 3,
        in_flight: 2,
        flags: 0,
    };
    let (w, h) = (37, 21);
    let check = |f: &sdfmarch::frame::Frame, what: &str| {
        assert!(!f.has_surface(), "{what}");
        assert_eq!((f.width, f.height), (w, h), "{what}");
        for y in 0..h {
            for x in 0..w {
                let want = expected(x, y);
                let i = f.index(x, y);
                let alpha = if want.outcome == 0 { 1.0 } else { 0.0 };
                let [r, g, b, _] = want.rgba;
                assert_eq!(f.color[i], [r, g, b, alpha], "{what}: ({x}, {y})");
                assert_eq!(f.steps[i], want.steps, "{what}: ({x}, {y})");
                assert_eq!(f.outcome[i] as u32, want.outcome, "{what}: ({x}, {y})");
            }
        }
    };
    let frame = ctx
        .render_frame(&kernel, w, h, &config, &mut |_, _| {})
        .unwrap();
    assert_eq!(frame.plan.record, RecordLayout::Colour);
    assert_eq!(frame.plan.tile_bytes, 16 * 8 * COLOUR_RECORD_BYTES);
    check(&frame.frame, "render_frame");
    let mut whole = Collect::new(w, h);
    let mut rows = Assembler::new(w, 0..h, &mut whole);
    ctx.render_stream(&kernel, w, h, 0..h, &config, &mut rows, &mut |_, _| {})
        .unwrap();
    rows.finish().unwrap();
    check(&whole.into_frame(), "render_stream");
    let refused = ctx
        .render(&kernel, w, h, &config, &mut |_, _| {})
        .unwrap_err();
    assert!(refused.to_string().contains("render_frame"), "{refused}");

    let odd = "#version 430\nlayout(local_size_x_id = 0, local_size_y_id = 1) in;\n\
        struct R { vec4 a; vec4 b; };\n\
        layout(std430, set = 0, binding = 0) writeonly buffer Out { R px[]; };\n\
        void main() { px[gl_GlobalInvocationID.x].a = vec4(1.0); }\n";
    let words = sdfmarch::codegen::compile_glsl("odd.comp", odd).unwrap();
    let err = ctx.pipeline(&words, [8, 8]).unwrap_err().to_string();
    assert!(err.contains("array stride is 32 bytes"), "{err}");
    drop((kernel, frame));
    assert_clean(teardown(ctx));
}

#[test]
fn kernels_over_scene_data_of_the_same_lengths_are_told_apart_by_their_contents() {
    // The context's kernels are keyed by the SPIR-V and the scene data chunks' lengths, not by
    // the data's bytes: two scenes whose kernels are the same SPIR-V over culling structures of
    // the same size are still two kernels, each found again from the same allocation or from
    // an equal copy of its data.
    use sdfmarch::codegen::{self, Variant};
    let scene = sdfmarch::report::bench::floor_grid_scene(256).unwrap();
    let f32 = sdfmarch::Precision::F32;
    let k = codegen::generate(&scene, &scene.analyse(), f32, Variant::Specialised);
    assert!(
        !k.data.is_empty(),
        "a floor grid of 256 spheres has culling structures"
    );
    let spirv = codegen::compile(&k).unwrap();
    let mut changed = k.data.clone();
    let last = changed[0].len() - 1;
    changed[0][last] ^= 1;
    let (data, other): (SceneData, SceneData) = (k.data.clone().into(), changed.into());
    let ctx = context(true);
    let a = ctx.pipeline_with_data(&spirv, [8, 8], &data).unwrap();
    let b = ctx.pipeline_with_data(&spirv, [8, 8], &other).unwrap();
    assert!(!Arc::ptr_eq(&a, &b));
    let copy: SceneData = k.data.clone().into();
    for (d, want) in [(&data, &a), (&copy, &a), (&other, &b)] {
        let found = ctx.pipeline_with_data(&spirv, [8, 8], d).unwrap();
        assert!(Arc::ptr_eq(&found, want));
    }
    assert_eq!(ctx.kernel_count(), 2);
    drop((a, b));
    assert_clean(teardown(ctx));
}

/// A device is chosen by (part of) its name or its driver: two lavapipes of different Mesa
/// releases share one device name, and `--device "Mesa 25"` matched nothing. The driver words
/// leave out an empty driver information (SwiftShader's) instead of a stray space.
#[test]
fn a_device_is_chosen_by_its_name_or_its_driver() {
    let devices = list_devices().unwrap_or_else(|e| panic!("the GPU tests need Vulkan: {e}"));
    for d in &devices {
        assert_eq!(d.driver(), d.driver().trim(), "{d:?}");
        assert!(!d.driver().contains("  "), "{d:?}");
        if let Some(word) = d.driver_info.split_whitespace().next() {
            let by_driver = DeviceSelector::Name(word.to_string());
            assert!(by_driver.matches(d), "{word} does not choose {}", d.name);
            assert!(by_driver.to_string().contains("name or driver"));
        }
    }
    assert_eq!(driver_words("SwiftShader driver", ""), "SwiftShader driver");
    assert_eq!(
        driver_words("llvmpipe", "Mesa 22.3.6 (LLVM 15.0.6)"),
        "llvmpipe Mesa 22.3.6 (LLVM 15.0.6)"
    );
}
