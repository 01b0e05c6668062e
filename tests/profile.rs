//! `sdfmarch profile` and the tuning cache, on whatever Vulkan driver the machine has (lavapipe
//! on the project's machines; without a driver these tests fail with the install hint).
//!
//! - A sweep of a tiny image times every configuration (times > 0), and every render of every
//!   configuration is bit-identical to the default configuration's image.
//! - Invalid sizes are refused before any Vulkan object is created or any work is submitted.
//! - The tuning cache round-trips; a stale entry (another driver) is ignored; `render` uses a
//!   saved entry and says so, unless `--tile`/`--workgroup` are given.

use std::collections::HashMap;
use std::path::Path;
use std::process::Output;

use sdfmarch::Precision;
use sdfmarch::codegen::Variant;
use sdfmarch::frame::Frame;
use sdfmarch::gpu::{GpuOptions, teardown};
use sdfmarch::render::VulkanRenderer;
use sdfmarch::render::tuning::{
    self, Lookup, TuningCache, TuningEntry, TuningError, TuningKey, size_class,
};
use sdfmarch::report::profile::{
    self, Configuration, Profile, ProfileError, ProfileSpec, default_configuration,
};
use sdfmarch::scene::Scene;

mod common;
use common::output_text as text;

const W: u32 = 41;
const H: u32 = 29;

fn renderer(validation: bool) -> VulkanRenderer {
    VulkanRenderer::new(&GpuOptions {
        validation,
        ..GpuOptions::default()
    })
    .unwrap_or_else(|e| {
        panic!(
            "the profile tests need a Vulkan driver and VK_LAYER_KHRONOS_validation, e.g. \
             `apt-get install libvulkan1 mesa-vulkan-drivers vulkan-validationlayers`: {e}"
        )
    })
}

fn assert_clean_teardown(r: VulkanRenderer) {
    let report = teardown(r.into_context());
    assert!(report.is_clean(), "teardown: {report}");
}

fn bits(f: &Frame, i: usize) -> [u32; 6] {
    let [r, g, b, a] = f.color[i].map(f32::to_bits);
    [r, g, b, a, f.steps[i], f.outcome[i] as u32]
}

#[test]
fn a_sweep_times_every_configuration_and_never_changes_the_image() {
    let r = renderer(true);
    let scene = Scene::seed();
    let mut spec = ProfileSpec::new(r.context(), W, H);
    spec.workgroups = vec![[1, 1], [8, 4], [8, 8], [16, 16], [32, 8], [64, 1]];
    spec.tiles = vec![[16, 16], [41, 8], [W, H]];
    spec.warmup = 1;
    spec.repeats = 2;
    let default = default_configuration(W, H);
    assert_eq!(
        default,
        Configuration {
            workgroup: [8, 8],
            tile: [W, H]
        }
    );

    // Every render, as the sweep sees it: the first is the default's (the reference).
    let mut first: Option<(Configuration, Vec<[u32; 6]>)> = None;
    let mut renders: HashMap<Configuration, usize> = HashMap::new();
    let mut differing = Vec::new();
    let mut last_done = 0;
    let p = profile::run(&r, &scene, "seed", &spec, &mut |o| {
        assert_eq!(o.done, last_done + 1, "renders are reported in order");
        last_done = o.done;
        let f = &o.render.frame;
        assert!(!f.has_surface(), "the sweep times the colour record");
        let b: Vec<[u32; 6]> = (0..f.len()).map(|i| bits(f, i)).collect();
        let (c0, reference) = first.get_or_insert_with(|| (o.config, b.clone()));
        assert_eq!(*c0, default, "the default configuration renders first");
        let n = reference.iter().zip(&b).filter(|(x, y)| x != y).count();
        if n > 0 || b.len() != reference.len() {
            differing.push((o.config, n));
        }
        *renders.entry(o.config).or_default() += 1;
        assert_eq!(o.render.plan.workgroup, o.config.workgroup);
        assert_eq!(o.render.plan.tile, o.config.tile);
    })
    .unwrap();

    // The image is a real picture (hits and misses), so equality is not trivially true.
    let (_, reference) = first.as_ref().unwrap();
    let hits = reference.iter().filter(|b| b[5] == 0).count();
    assert!(
        hits > 100 && hits < reference.len() - 100,
        "{hits} hits of {}",
        reference.len()
    );
    assert!(
        differing.is_empty(),
        "the dispatch size changed the image (configuration, differing pixels): {differing:?}"
    );

    // Every configuration, each rendered warm-up + repeats times, each with times > 0.
    assert_eq!(p.entries.len(), 6 * 3);
    assert_eq!(renders.len(), 18);
    assert!(renders.values().all(|&n| n == 3), "{renders:?}");
    assert_eq!(last_done, 18 * 3);
    check_entries(&p, &spec, default);
    assert!(p.timestamps);
    assert!(p.default_entry().is_default && (p.default_entry().speedup - 1.0).abs() < 1e-12);
    let best = p.ranked_ns(p.best());
    assert!(p.entries.iter().all(|e| p.ranked_ns(e) >= best));
    assert!(
        p.entries
            .windows(2)
            .all(|w| p.ranked_ns(&w[0]) <= p.ranked_ns(&w[1]))
    );
    assert!((p.best().speedup - p.ranked_ns(p.default_entry()) / best).abs() < 1e-9);
    let fit = p.overhead_gpu.as_ref().expect("three dispatch counts");
    assert_eq!(fit.per_workgroup.len(), 6);
    assert!(fit.ns_per_dispatch.is_finite());
    assert!(p.gpu_idle_per_dispatch_ns.unwrap() >= 0.0);

    let dir = tempfile::tempdir().unwrap();
    check_reports(&p, dir.path());

    // The best configuration's tuning entry is found again with a key made from the device.
    let cache_path = dir.path().join("cache").join(tuning::FILE_NAME);
    let mut cache = TuningCache::load(&cache_path).unwrap();
    cache.insert(p.tuning_entry());
    cache.save(&cache_path).unwrap();
    let key = TuningKey::new(
        r.context().info(),
        &scene,
        W,
        H,
        Precision::F32,
        Variant::Specialised,
    );
    match TuningCache::load(&cache_path).unwrap().lookup(&key) {
        Lookup::Hit(e) => {
            assert_eq!(e.workgroup, p.best().config.workgroup);
            assert_eq!(e.tile, p.best().config.tile);
        }
        other => panic!("expected a hit, got {other:?}"),
    }
    assert_clean_teardown(r);
}

/// Every configuration of the spec's grid is in the profile, rendered and timed sensibly.
fn check_entries(p: &Profile, spec: &ProfileSpec, default: Configuration) {
    for wg in &spec.workgroups {
        for tile in &spec.tiles {
            let c = Configuration {
                workgroup: *wg,
                tile: *tile,
            };
            let e = p
                .entry(c)
                .unwrap_or_else(|| panic!("{c} missing from the profile"));
            assert!(e.on_grid);
            assert_eq!(e.is_default, c == default);
            let tiles = (W.div_ceil(tile[0]) * H.div_ceil(tile[1])) as usize;
            assert_eq!(e.tiles, tiles, "{c}");
            let gpu = e.gpu.as_ref().expect("lavapipe has timestamps");
            let kernel = e.kernel.as_ref().unwrap();
            for s in [gpu, kernel, &e.wall] {
                assert_eq!(s.samples_ns.len(), 2, "{c}");
                assert!(s.min_ns > 0.0 && s.min_ns <= s.median_ns && s.median_ns <= s.max_ns);
            }
            if e.tiles == 1 {
                // One dispatch: the frame's GPU time is that dispatch's time.
                assert_eq!(kernel.samples_ns, gpu.samples_ns, "{c}");
            }
            assert!(e.gpu_rays_per_s.unwrap() > 0.0 && e.wall_rays_per_s > 0.0);
            assert!(e.speedup.is_finite() && e.speedup > 0.0);
            assert!(e.host_overhead_per_dispatch_ns.unwrap().is_finite());
            assert_eq!(e.differing_pixels, 0, "{c}");
        }
    }
}

/// The reports of a profile: table, summary, CSV, JSON, heat map (written into `dir`).
fn check_reports(p: &Profile, dir: &Path) {
    let table = p.table();
    assert_eq!(table.lines().count(), 19, "{table}");
    assert!(table.contains("(default)"));
    let summary = p.summary();
    assert!(
        summary.contains("best: ") && summary.contains("bit-identical"),
        "{summary}"
    );
    let written = p.write(&dir.join("seed")).unwrap();
    let csv = std::fs::read_to_string(&written.csv).unwrap();
    assert_eq!(csv.lines().count(), 19);
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert!(csv.lines().all(|l| l.split(',').count() == header.len()));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&written.json).unwrap()).unwrap();
    assert_eq!(json["entries"].as_array().unwrap().len(), 18);
    assert_eq!(json["width"], W);
    let png = written
        .png
        .as_ref()
        .expect("the tests build with the feature `plots`");
    let png = image::open(png).unwrap().to_rgb8();
    assert_eq!(png.dimensions(), p.heat_map().dimensions());
    let mut colours: Vec<[u8; 3]> = png.pixels().map(|p| p.0).collect();
    colours.sort();
    colours.dedup();
    assert!(
        colours.len() > 20,
        "the heat map has {} colours",
        colours.len()
    );
}

#[test]
fn invalid_sizes_are_refused_before_any_work() {
    let r = renderer(true);
    let scene = Scene::seed();
    let ctx = r.context();
    let info = ctx.info().clone();
    let live = ctx.live_objects();
    let created = live.total_created();
    // Too many invocations although each side is within maxComputeWorkGroupSize.
    let wide = info.max_compute_work_group_size[0].min(info.max_compute_work_group_invocations);
    let too_many = [wide, info.max_compute_work_group_invocations / wide + 1];
    assert!(too_many[1] <= info.max_compute_work_group_size[1]);
    let good = ProfileSpec {
        workgroups: vec![[8, 8], [16, 16]],
        tiles: vec![[16, 16], [W, H]],
        ..ProfileSpec::new(ctx, W, H)
    };
    // Each bad value comes last, after valid ones: a sweep that checked lazily would already
    // have built pipelines and submitted renders.
    let cases: Vec<(ProfileSpec, Vec<&str>)> = vec![
        (
            ProfileSpec {
                workgroups: vec![[8, 8], [0, 8]],
                ..good.clone()
            },
            vec!["0×8", "at least 1"],
        ),
        (
            ProfileSpec {
                workgroups: vec![[8, 8], [info.max_compute_work_group_size[0] + 1, 1]],
                ..good.clone()
            },
            vec!["maxComputeWorkGroupSize[0]"],
        ),
        (
            ProfileSpec {
                workgroups: vec![[8, 8], [1, info.max_compute_work_group_size[1] + 1]],
                ..good.clone()
            },
            vec!["maxComputeWorkGroupSize[1]"],
        ),
        (
            ProfileSpec {
                workgroups: vec![[8, 8], too_many],
                ..good.clone()
            },
            vec!["maxComputeWorkGroupInvocations"],
        ),
        (
            ProfileSpec {
                tiles: vec![[16, 16], [16, 0]],
                ..good.clone()
            },
            vec!["invalid tile 16×0", "at least 1"],
        ),
        (
            ProfileSpec {
                tiles: vec![[16, 16], [W + 1, H]],
                ..good.clone()
            },
            vec!["invalid tile 42×29", "larger than the 41×29 image"],
        ),
        (
            ProfileSpec {
                tiles: vec![[16, 16], [W, H + 1]],
                ..good.clone()
            },
            vec!["larger than the 41×29 image"],
        ),
        (
            ProfileSpec {
                repeats: 0,
                ..good.clone()
            },
            vec!["repeats must be at least 1"],
        ),
        (
            ProfileSpec {
                workgroups: vec![],
                ..good.clone()
            },
            vec!["no workgroup sizes"],
        ),
        (
            ProfileSpec {
                width: 0,
                ..good.clone()
            },
            vec!["at least 1"],
        ),
    ];
    for (spec, needles) in cases {
        let mut observed = 0;
        let err = profile::run(&r, &scene, "seed", &spec, &mut |_| observed += 1)
            .expect_err("an invalid sweep must be refused");
        let msg = err.to_string();
        for n in needles {
            assert!(msg.contains(n), "expected {n:?} in {msg:?}");
        }
        assert!(
            matches!(
                err,
                ProfileError::Gpu(_)
                    | ProfileError::TileLargerThanImage { .. }
                    | ProfileError::Invalid(_)
            ),
            "{err:?}"
        );
        assert_eq!(observed, 0, "{msg}: a render ran");
        assert_eq!(
            live.total_created(),
            created,
            "{msg}: Vulkan objects were created: {live:?}"
        );
        assert_eq!(r.context().kernel_count(), 0, "{msg}: a pipeline was built");
        assert_eq!(r.context().memory_stats().peak_buffer_bytes, 0, "{msg}");
    }
    // The good sweep itself passes the same checks.
    assert_eq!(profile::configurations(ctx, &good).unwrap().len(), 4);
    assert_clean_teardown(r);
}

fn key(driver_info: &str, class: u32) -> TuningKey {
    TuningKey {
        device_uuid: "6d657361-3232-2e33-2e36-000000000000".into(),
        driver_version: "0.0.1".into(),
        driver_info: driver_info.into(),
        scene_hash: format!("{:016x}", Scene::seed().content_hash()),
        size_class: class,
        precision: Precision::F32,
        variant: "specialised".into(),
    }
}

#[test]
fn the_tuning_cache_round_trips_and_ignores_stale_entries() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nested").join(tuning::FILE_NAME);
    // A missing file is an empty cache.
    assert_eq!(TuningCache::load(&path).unwrap(), TuningCache::default());
    let k = key("Mesa 22.3.6 (LLVM 15.0.6)", size_class(1024, 768));
    let mut cache = TuningCache::default();
    cache.insert(TuningEntry::new(
        k.clone(),
        "llvmpipe",
        [16, 8],
        [128, 128],
        [1024, 768],
    ));
    let other_size = key("Mesa 22.3.6 (LLVM 15.0.6)", size_class(97, 61));
    cache.insert(TuningEntry::new(
        other_size.clone(),
        "llvmpipe",
        [8, 8],
        [97, 61],
        [97, 61],
    ));
    cache.save(&path).unwrap();
    let loaded = TuningCache::load(&path).unwrap();
    assert_eq!(loaded, cache, "the cache round-trips");
    assert!(
        matches!(loaded.lookup(&k), Lookup::Hit(e) if e.workgroup == [16, 8] && e.tile == [128, 128])
    );
    // The same size class covers 1024×1024, not 640×480.
    assert!(matches!(
        loaded.lookup(&key(&k.driver_info, size_class(1024, 1024))),
        Lookup::Hit(_)
    ));
    assert!(matches!(
        loaded.lookup(&key(&k.driver_info, size_class(640, 480))),
        Lookup::Miss
    ));
    // Another driver version or driver: stale, ignored.
    let newer = TuningKey {
        driver_info: "Mesa 23.1.0 (LLVM 16.0.0)".into(),
        ..k.clone()
    };
    assert!(matches!(loaded.lookup(&newer), Lookup::Stale(e) if e.key == k));
    let bumped = TuningKey {
        driver_version: "0.0.2".into(),
        ..k.clone()
    };
    assert!(matches!(loaded.lookup(&bumped), Lookup::Stale(_)));
    // Other device, scene, precision or variant: nothing.
    for miss in [
        TuningKey {
            device_uuid: "00000000-0000-0000-0000-000000000000".into(),
            ..k.clone()
        },
        TuningKey {
            scene_hash: "0000000000000000".into(),
            ..k.clone()
        },
        TuningKey {
            precision: Precision::F64,
            ..k.clone()
        },
        TuningKey {
            variant: "all-features".into(),
            ..k.clone()
        },
    ] {
        assert!(matches!(loaded.lookup(&miss), Lookup::Miss), "{miss:?}");
    }
    // Saving with the new driver replaces the stale entry.
    let mut updated = loaded.clone();
    let replaced = updated
        .insert(TuningEntry::new(
            newer.clone(),
            "llvmpipe",
            [32, 8],
            [256, 256],
            [1024, 768],
        ))
        .expect("the stale entry is replaced");
    assert_eq!(replaced.key, k);
    assert_eq!(updated.entries.len(), 2);
    assert!(matches!(updated.lookup(&newer), Lookup::Hit(e) if e.workgroup == [32, 8]));
    assert!(matches!(updated.lookup(&k), Lookup::Stale(_)));

    // Broken files are clear errors naming the file.
    std::fs::write(&path, "{ not json").unwrap();
    let e = TuningCache::load(&path).unwrap_err();
    assert!(
        matches!(e, TuningError::Parse { .. }) && e.to_string().contains("tuning.json"),
        "{e}"
    );
    std::fs::write(&path, r#"{"version": 99, "entries": []}"#).unwrap();
    let e = TuningCache::load(&path).unwrap_err();
    assert!(e.to_string().contains("format version 99"), "{e}");
}

fn sdfmarch(dir: &Path, cache: &Path, args: &[&str]) -> Output {
    common::run_sdfmarch(dir, args, &[(tuning::CACHE_DIR_ENV, cache.as_os_str())])
}

#[test]
fn the_cli_profiles_saves_and_render_uses_the_saved_configuration() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("cache");
    let size = format!("{W}x{H}");
    let o = sdfmarch(
        dir.path(),
        &cache,
        &[
            "profile",
            "--size",
            &size,
            "--workgroups",
            "16x4,8x8",
            "--tiles",
            "16x16,whole",
            "--warmup",
            "0",
            "--repeats",
            "1",
            "--validation",
            "--save",
            "-o",
            "seed-profile",
        ],
    );
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    for needle in [
        "rank",
        "(default)",
        "best: workgroup",
        "bit-identical",
        "0 warnings or errors",
        "saved workgroup",
    ] {
        assert!(t.contains(needle), "missing {needle:?} in:\n{t}");
    }
    for ext in ["csv", "json", "png"] {
        assert!(
            dir.path().join(format!("seed-profile.{ext}")).is_file(),
            "{ext}"
        );
    }
    let cache_file = cache.join(tuning::FILE_NAME);
    let saved = TuningCache::load(&cache_file).unwrap();
    assert_eq!(saved.entries.len(), 1);
    let best = saved.entries[0].clone();

    // render picks the entry up and says so; explicit flags override it.
    let tuned = sdfmarch(
        dir.path(),
        &cache,
        &["render", "--size", &size, "-o", "tuned.exr"],
    );
    let t = text(&tuned);
    assert!(tuned.status.success(), "{t}");
    let expected = format!(
        "tuning: using workgroup {}x{}, tile {}x{}",
        best.workgroup[0], best.workgroup[1], best.tile[0], best.tile[1]
    );
    assert!(t.contains(&expected), "expected {expected:?} in:\n{t}");
    let expected_tiles = (W.div_ceil(best.tile[0]) * H.div_ceil(best.tile[1])).to_string();
    assert!(t.contains(&format!("over {expected_tiles} tiles")), "{t}");
    for flags in [&["--tile", "16x16"][..], &["--workgroup", "8x8"][..]] {
        let mut args = vec!["render", "--size", &size, "-o", "flags.exr"];
        args.extend_from_slice(flags);
        let o = sdfmarch(dir.path(), &cache, &args);
        assert!(
            o.status.success() && !text(&o).contains("tuning:"),
            "{flags:?}: {}",
            text(&o)
        );
    }
    // Another size class: no entry, nothing said.
    let o = sdfmarch(
        dir.path(),
        &cache,
        &["render", "--size", "97x61", "-o", "other.png"],
    );
    assert!(
        o.status.success() && !text(&o).contains("tuning:"),
        "{}",
        text(&o)
    );
    // The tuned render is the same image as an explicitly configured one.
    let a = image::open(dir.path().join("tuned.exr"))
        .unwrap()
        .to_rgba32f();
    let b = image::open(dir.path().join("flags.exr"))
        .unwrap()
        .to_rgba32f();
    assert!(
        a.pixels()
            .zip(b.pixels())
            .all(|(x, y)| x.0.map(f32::to_bits) == y.0.map(f32::to_bits))
    );

    // A stale entry (another driver) is ignored, and render says so.
    let mut stale = saved.clone();
    stale.entries[0].key.driver_info = "Mesa 0.0.0 (an older driver)".into();
    stale.save(&cache_file).unwrap();
    let o = sdfmarch(
        dir.path(),
        &cache,
        &["render", "--size", &size, "-o", "stale.png"],
    );
    let t = text(&o);
    assert!(
        o.status.success() && t.contains("ignoring the stale tuning cache entry"),
        "{t}"
    );
    assert!(!t.contains("tuning: using"), "{t}");

    // Invalid sizes: clear errors, non-zero exit, no panic.
    the_cli_refuses_invalid_sizes(dir.path(), &cache, &size);
}

/// `profile` with invalid sizes: a clear error, a non-zero exit, no panic.
fn the_cli_refuses_invalid_sizes(dir: &Path, cache: &Path, size: &str) {
    let cases: &[(&[&str], &str)] = &[
        (&["--tiles", "64x64"], "larger than the 41×29 image"),
        (
            &["--workgroups", "8x8,2048x1"],
            "maxComputeWorkGroupSize[0]",
        ),
        (&["--workgroups", "0x8"], "at least 1"),
        (&["--tiles", "banana"], "expected WxH"),
        (&["--repeats", "0"], "repeats must be at least 1"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["profile", "--size", size];
        args.extend_from_slice(extra);
        let o = sdfmarch(dir, cache, &args);
        let t = text(&o);
        assert!(!o.status.success(), "{args:?} should fail:\n{t}");
        assert!(t.contains(needle), "{args:?}: expected {needle:?} in:\n{t}");
        assert!(!t.contains("panicked"), "{args:?} panicked:\n{t}");
    }
}
