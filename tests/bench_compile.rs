//! The kernel caches the bench's compile measurement rests on (a second renderer on a cache
//! folder, a kernel read or compiled ahead of the device), the compile targets, and the seed
//! drawn with a kernel no cache has seen (no timings are asserted).

use sdfmarch::gpu::GpuOptions;
use sdfmarch::render::{KernelSource, VulkanRenderer, VulkanSettings};
use sdfmarch::report::bench;
use sdfmarch::scene::Scene;

fn options() -> GpuOptions {
    GpuOptions {
        validation: true,
        ..GpuOptions::default()
    }
}

/// A render of `scene` at 33×21 with the default settings (the cache tests' picture).
fn small(r: &VulkanRenderer, scene: &Scene) -> sdfmarch::render::Rendered {
    r.render(scene, 33, 21, &VulkanSettings::default(), &mut |_, _| {})
        .unwrap()
}

/// [`small`], asserting that no kernel was generated on this thread for it: the renderer took
/// the kernel it was handed (read or compiled ahead on another thread) or read it from the disk.
fn small_generating_nothing(r: &VulkanRenderer, scene: &Scene) -> sdfmarch::render::Rendered {
    let generated = sdfmarch::codegen::kernels_generated_on_this_thread();
    let out = small(r, scene);
    assert_eq!(
        sdfmarch::codegen::kernels_generated_on_this_thread(),
        generated,
        "a kernel was generated on the render's thread"
    );
    out
}

/// Overwrites every kernel cache entry in the cache folder `dir` with bytes that are no entry.
fn damage_every_entry(dir: &std::path::Path) {
    let entries = dir
        .join(sdfmarch::render::SPIRV_CACHE_DIR)
        .read_dir()
        .unwrap();
    for entry in entries {
        std::fs::write(entry.unwrap().path(), b"not spir-v").unwrap();
    }
}

/// `f` run on a thread of its own (as `render` reads or compiles a kernel ahead).
fn on_another_thread<T: Send>(f: impl FnOnce() -> T + Send) -> T {
    std::thread::scope(|t| t.spawn(f).join().unwrap())
}

#[test]
fn a_second_renderer_on_the_cache_folder_skips_compilation() {
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::seed();
    let s = VulkanSettings::default();
    let first = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    let a = first.render(&scene, 41, 29, &s, &mut |_, _| {}).unwrap();
    assert_eq!(a.kernel_source, Some(KernelSource::Compiled));
    let again = first.render(&scene, 41, 29, &s, &mut |_, _| {}).unwrap();
    assert_eq!(again.kernel_source, Some(KernelSource::Memory));
    // The new pipeline was warmed up (the driver's deferred compile, a dispatch of one
    // workgroup, before the render), the known one is not again; the pictures are the same.
    assert!(!a.warmup.is_zero() && again.warmup.is_zero());
    assert!(again.pipeline.is_zero());
    assert_eq!(a.frame, again.frame);
    assert!(first.cache_warning().is_none());
    drop(first);
    assert!(
        dir.path()
            .join(sdfmarch::render::PIPELINE_CACHE_FILE)
            .is_file()
    );
    let second = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    let generated = sdfmarch::codegen::kernels_generated_on_this_thread();
    let b = second.render(&scene, 41, 29, &s, &mut |_, _| {}).unwrap();
    assert_eq!(b.kernel_source, Some(KernelSource::Disk));
    assert_eq!(
        sdfmarch::codegen::kernels_generated_on_this_thread(),
        generated,
        "a kernel from the disk cache was generated (planned) again"
    );
    assert_eq!(a.frame, b.frame);
    drop(second);
    // A damaged cache entry is not trusted: the kernel is compiled again, the image unchanged.
    damage_every_entry(dir.path());
    let third = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    let c = third.render(&scene, 41, 29, &s, &mut |_, _| {}).unwrap();
    assert_eq!(c.kernel_source, Some(KernelSource::Compiled));
    assert_eq!(a.frame, c.frame);
    // Another scene misses the cache.
    let d = third
        .render(
            &bench::scaled_scene(16).unwrap(),
            41,
            29,
            &s,
            &mut |_, _| {},
        )
        .unwrap();
    assert_eq!(d.kernel_source, Some(KernelSource::Compiled));
    let report = sdfmarch::gpu::teardown(third.into_context());
    assert!(report.is_clean(), "{report}");
}

/// The cache folder's kernel entries: file name and size.
fn entries(dir: &std::path::Path) -> Vec<(String, u64)> {
    let mut list: Vec<(String, u64)> =
        std::fs::read_dir(dir.join(sdfmarch::render::SPIRV_CACHE_DIR))
            .unwrap()
            .map(|e| e.unwrap())
            .map(|e| {
                (
                    e.file_name().into_string().unwrap(),
                    e.metadata().unwrap().len(),
                )
            })
            .collect();
    list.sort();
    list
}

#[test]
fn the_kernel_cache_keeps_within_its_bound_the_kernels_used_last() {
    let dir = tempfile::tempdir().unwrap();
    let seed = Scene::seed();
    let one = bench::scaled_scene(1).unwrap();
    let sixteen = bench::scaled_scene(16).unwrap();
    let first = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    small(&first, &seed);
    let after_seed = entries(dir.path());
    small(&first, &one);
    let both = entries(dir.path());
    assert_eq!((after_seed.len(), both.len()), (1, 2), "{both:?}");
    drop(first);
    // A new process reads the seed's kernel: it is used last now, the sphere's before it.
    let mut second = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    assert_eq!(
        small(&second, &seed).kernel_source,
        Some(KernelSource::Disk)
    );
    // Room for the seed's entry and the sixteen spheres' (its size from a folder of its own):
    // the least recently used (the sphere's) goes when the sixteen spheres' entry is written.
    let probe = tempfile::tempdir().unwrap();
    small(
        &VulkanRenderer::with_cache_dir(&options(), probe.path()).unwrap(),
        &sixteen,
    );
    let (seed_bytes, sixteen_bytes) = (after_seed[0].1, entries(probe.path())[0].1);
    second.set_kernel_cache_limit(seed_bytes + sixteen_bytes);
    assert_eq!(
        small(&second, &sixteen).kernel_source,
        Some(KernelSource::Compiled)
    );
    let now = entries(dir.path());
    assert_eq!(now.len(), 2, "{now:?}");
    assert!(
        now.contains(&after_seed[0]),
        "the seed's entry stays: {now:?}"
    );
    let sphere = both.iter().find(|e| e != &&after_seed[0]).unwrap();
    assert!(!now.contains(sphere), "the sphere's entry went: {now:?}");
    assert_eq!(
        now.iter().map(|e| e.1).sum::<u64>(),
        seed_bytes + sixteen_bytes
    );
    assert!(second.cache_warning().is_none());
    // A bound no entry fits keeps the one just written.
    second.set_kernel_cache_limit(0);
    assert_eq!(
        small(&second, &one).kernel_source,
        Some(KernelSource::Compiled)
    );
    assert_eq!(entries(dir.path()), vec![sphere.clone()]);
    drop(second);
    let third = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    assert_eq!(small(&third, &one).kernel_source, Some(KernelSource::Disk));
    assert_eq!(
        small(&third, &seed).kernel_source,
        Some(KernelSource::Compiled)
    );
    let report = sdfmarch::gpu::teardown(third.into_context());
    assert!(report.is_clean(), "{report}");
}

#[test]
fn a_kernel_read_ahead_of_the_device_is_taken_as_from_the_cache() {
    // What `render` does with a cache folder: the kernel is read on another thread while the
    // device opens, and the renderer takes it (reported as from the disk cache, not compiled).
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::seed();
    let s = VulkanSettings::default();
    let first = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    let a = small(&first, &scene);
    drop(first);
    let ahead = on_another_thread(|| VulkanRenderer::read_ahead(dir.path(), &scene, &s));
    let second = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    second.adopt(ahead);
    let b = small_generating_nothing(&second, &scene);
    assert_eq!(b.kernel_source, Some(KernelSource::Disk));
    assert_eq!(a.frame, b.frame);
    // Read ahead for other settings (f64) or another scene: nothing cached, compiled as usual.
    let f64s = VulkanSettings {
        precision: sdfmarch::Precision::F64,
        ..s
    };
    second.adopt(VulkanRenderer::read_ahead(dir.path(), &scene, &f64s));
    let other = bench::scaled_scene(16).unwrap();
    second.adopt(VulkanRenderer::read_ahead(dir.path(), &other, &s));
    let c = small(&second, &other);
    assert_eq!(c.kernel_source, Some(KernelSource::Compiled));
    assert!(second.cache_warning().is_none());
    drop(second);
    // A damaged entry read ahead: deleted and reported once adopted, the kernel compiled anew.
    damage_every_entry(dir.path());
    let ahead = VulkanRenderer::read_ahead(dir.path(), &scene, &s);
    let third = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    third.adopt(ahead);
    let warning = third.cache_warning().expect("the damaged entry reported");
    assert!(warning.contains("damaged"), "{warning}");
    let d = small(&third, &scene);
    assert_eq!(d.kernel_source, Some(KernelSource::Compiled));
    assert_eq!(a.frame, d.frame);
    let report = sdfmarch::gpu::teardown(third.into_context());
    assert!(report.is_clean(), "{report}");
    // A renderer without a cache folder ignores what was read ahead, problems included.
    let plain = VulkanRenderer::new(&options()).unwrap();
    plain.adopt(VulkanRenderer::read_ahead(
        &dir.path().join("not-a-folder").join("x"),
        &scene,
        &s,
    ));
    std::fs::write(dir.path().join("not-a-folder"), b"a file").unwrap();
    plain.adopt(VulkanRenderer::read_ahead(
        &dir.path().join("not-a-folder"),
        &scene,
        &s,
    ));
    assert!(plain.cache_warning().is_none());
    let e = small(&plain, &scene);
    assert_eq!(e.kernel_source, Some(KernelSource::Compiled));
}

#[test]
fn a_kernel_compiled_ahead_of_the_device_is_taken_saved_and_drawn_the_same() {
    // What `render` does on a cache miss: the kernel is compiled on another thread while the
    // device opens; the renderer takes it (compiled, nothing generated on the render's thread)
    // and saves it, so the next process reads it.
    let dir = tempfile::tempdir().unwrap();
    let scene = Scene::seed();
    let s = VulkanSettings::default();
    let ahead = on_another_thread(|| VulkanRenderer::compile_ahead(Some(dir.path()), &scene, &s));
    let first = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    first.adopt(ahead);
    let a = small_generating_nothing(&first, &scene);
    assert_eq!(a.kernel_source, Some(KernelSource::Compiled));
    assert!(
        a.compile > std::time::Duration::ZERO,
        "its compile time is reported"
    );
    assert!(first.cache_warning().is_none());
    drop(first);
    // Saved by the renderer: a second one reads it, and so does compile_ahead (nothing compiled).
    let again = VulkanRenderer::compile_ahead(Some(dir.path()), &scene, &s);
    let second = VulkanRenderer::with_cache_dir(&options(), dir.path()).unwrap();
    second.adopt(again);
    let b = small_generating_nothing(&second, &scene);
    assert_eq!(b.kernel_source, Some(KernelSource::Disk));
    assert_eq!(a.frame, b.frame);
    drop(second);
    // Without a cache folder: compiled ahead all the same, and taken by a plain renderer.
    let plain = VulkanRenderer::new(&options()).unwrap();
    plain.adopt(on_another_thread(|| {
        VulkanRenderer::compile_ahead(None, &scene, &s)
    }));
    let c = small_generating_nothing(&plain, &scene);
    assert_eq!(c.kernel_source, Some(KernelSource::Compiled));
    assert_eq!(a.frame, c.frame);
    let report = sdfmarch::gpu::teardown(plain.into_context());
    assert!(report.is_clean(), "{report}");
}

#[test]
fn the_compile_targets_bound_cold_and_warm_ready_and_need_the_disk_cache() {
    let report = |cold_s: f64, warm_s: f64, warm_source| bench::CompileReport {
        cold_source: KernelSource::Compiled,
        cold_s,
        cold_compiler_startup_s: 0.0,
        cold_compile_s: 0.0,
        cold_pipeline_s: 0.0,
        cold_warmup_s: 0.0,
        cold_render_s: 0.0,
        cold_after_device_s: 0.0,
        warm_s,
        warm_compile_s: 0.0,
        warm_pipeline_s: 0.0,
        warm_warmup_s: 0.0,
        warm_source,
        warm_render_s: 0.0,
        warm_after_device_s: 0.0,
        cold_runs_s: vec![cold_s],
        warm_runs_s: vec![warm_s],
        pipeline_cache_bytes: 0,
        identical: true,
        max_steps: 257,
        scene: "seed".into(),
    };
    let met = |r: &bench::CompileReport| {
        bench::compile_targets(r)
            .iter()
            .map(|t| t.met)
            .collect::<Vec<_>>()
    };
    assert_eq!(met(&report(0.149, 0.019, KernelSource::Disk)), [true, true]);
    assert_eq!(
        met(&report(0.151, 0.021, KernelSource::Disk)),
        [false, false]
    );
    // A warm figure whose kernel was compiled again measured something else.
    assert_eq!(
        met(&report(0.1, 0.01, KernelSource::Compiled)),
        [true, false]
    );
    // And a cold figure whose kernel came from a cache.
    let from_disk = bench::CompileReport {
        cold_source: KernelSource::Disk,
        ..report(0.1, 0.01, KernelSource::Disk)
    };
    assert_eq!(met(&from_disk), [false, true]);
}

#[test]
fn the_compile_measurement_draws_the_seed_with_a_kernel_no_cache_has_seen() {
    use sdfmarch::Precision;
    use sdfmarch::codegen::{self, Variant};
    let seed = Scene::seed();
    let first = bench::seed_new_to_every_cache(1);
    let last = bench::seed_new_to_every_cache(bench::COMPILE_NONCES);
    let steps = |s: &Scene| s.settings.max_steps;
    assert_eq!(steps(&first), steps(&seed) + 1);
    assert_eq!(steps(&bench::seed_new_to_every_cache(0)), steps(&first));
    assert_eq!(
        steps(&bench::seed_new_to_every_cache(u32::MAX)),
        steps(&last)
    );
    // A kernel of its own for every nonce: no driver cache keyed on the code has it.
    let glsl =
        |s: &Scene| codegen::generate(s, &s.analyse(), Precision::F32, Variant::Specialised).source;
    assert_ne!(glsl(&first), glsl(&seed));
    assert_ne!(glsl(&first), glsl(&last));
    // The seed's picture, bit for bit: no ray of the seed reaches its step limit.
    let frame = |s: &Scene| {
        sdfmarch::render::render_cpu(s, 128, 96, Precision::F32, &|_| {})
            .unwrap()
            .frame
    };
    let expected = frame(&seed);
    assert!(frame(&first) == expected, "the nonce changed the picture");
    assert!(frame(&last) == expected, "the nonce changed the picture");
}
