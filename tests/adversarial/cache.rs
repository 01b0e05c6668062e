//! Items 1 and 5: the kernel caches are verified and rebuilt, never trusted blindly; cache
//! trouble is skipped with a warning; tuning entries are checked; `profile --save` locks.

use super::*;

const RENDER: [&str; 5] = ["render", "--size", "24x16", "-o", "out.png"];

/// The SPIR-V cache entries of a test folder.
fn spirv_entries(dir: &Path) -> Vec<PathBuf> {
    let d = dir.join(".cache/kernels/spirv");
    let mut v: Vec<PathBuf> = std::fs::read_dir(&d)
        .unwrap_or_else(|e| panic!("{}: {e}", d.display()))
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

/// The byte offsets of the instruction boundaries of the SPIR-V module held in `bytes` (found
/// by its magic number, wherever the cache file keeps it), past its header.
fn instruction_boundaries(bytes: &[u8]) -> Vec<usize> {
    let magic = 0x0723_0203u32.to_le_bytes();
    let start = bytes
        .windows(4)
        .position(|w| w == magic)
        .expect("the cache entry holds a SPIR-V module");
    let word = |i: usize| {
        let o = start + 4 * i;
        u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap())
    };
    let words = (bytes.len() - start) / 4;
    let mut out = Vec::new();
    let mut i = 5;
    while i < words {
        out.push(start + 4 * i);
        i += (word(i) >> 16).max(1) as usize;
    }
    out
}

#[test]
fn a_kernel_cut_at_an_instruction_boundary_or_anywhere_is_rebuilt_not_run() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let first = run(d, &RENDER);
    assert_ok(&first);
    let want = pixels(&d.join("out.png"));
    let entries = spirv_entries(d);
    assert_eq!(entries.len(), 1, "{entries:?}");
    let entry = &entries[0];
    let bytes = std::fs::read(entry).unwrap();
    let bounds = instruction_boundaries(&bytes);
    // Past the middle: a module that still parses instruction by instruction, cut short (this
    // made lavapipe crash in vkCreateComputePipelines), then cuts that split an instruction.
    let cuts = [
        bounds[bounds.len() * 2 / 3],
        bytes.len() - 3,
        bytes.len() / 2 + 1,
    ];
    for cut in cuts {
        std::fs::write(entry, &bytes[..cut]).unwrap();
        let o = run(d, &RENDER);
        assert_ok(&o);
        let t = text(&o);
        assert_eq!(
            t.matches("damaged").count(),
            1,
            "cut at {cut} of {}: one warning expected: {t}",
            bytes.len()
        );
        assert!(t.contains("generated and compiled"), "cut at {cut}: {t}");
        assert_eq!(
            pixels(&d.join("out.png")),
            want,
            "cut at {cut}: another image"
        );
        // Rebuilt: the next render takes it from the cache, without a word.
        let o = run(d, &RENDER);
        assert_ok(&o);
        let t = text(&o);
        assert!(
            t.contains("SPIR-V from the kernel cache") && !t.contains("warning:"),
            "cut at {cut}, next render: {t}"
        );
    }
}

#[test]
fn another_scenes_kernel_under_this_key_is_refused_and_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let other = scene_path("primitives.ron");
    let other = other.to_str().unwrap();
    assert_ok(&run(d, &RENDER));
    let seed_entry = spirv_entries(d);
    let want = pixels(&d.join("out.png"));
    assert_ok(&run(
        d,
        &["render", other, "--size", "24x16", "-o", "other.png"],
    ));
    let both = spirv_entries(d);
    let other_entry = both.iter().find(|p| !seed_entry.contains(p)).unwrap();
    std::fs::copy(other_entry, &seed_entry[0]).unwrap();
    let o = run(d, &RENDER);
    assert_ok(&o);
    let t = text(&o);
    assert!(t.contains("damaged") && t.contains("another key"), "{t}");
    assert_eq!(
        pixels(&d.join("out.png")),
        want,
        "the seed rendered with another scene's kernel"
    );
}

#[test]
fn a_kernel_with_scene_data_comes_from_the_cache_whole_and_a_changed_byte_of_it_is_found() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // 400 spheres: more than a kernel holds as literals, so it reads its culling structures
    // (BVH, cell lists) from scene data.
    std::fs::write(d.join("field.ron"), common::sphere_grid(400)).unwrap();
    let args = ["render", "field.ron", "--size", "32x24", "-o", "f.png"];
    let first = run(d, &args);
    assert_ok(&first);
    assert!(
        text(&first).contains("generated and compiled"),
        "{}",
        text(&first)
    );
    let want = pixels(&d.join("f.png"));
    let entries = spirv_entries(d);
    assert_eq!(entries.len(), 1, "{entries:?}");
    let bytes = std::fs::read(&entries[0]).unwrap();
    // The entry holds the SPIR-V and, after it, the scene data (well beyond the module).
    let module_at = bytes
        .windows(4)
        .position(|w| w == 0x0723_0203u32.to_le_bytes())
        .expect("the entry holds a SPIR-V module");
    assert!(
        bytes.len() > module_at + 4 * 1024,
        "no scene data in the entry"
    );
    let again = run(d, &args);
    assert_ok(&again);
    let t = text(&again);
    assert!(
        t.contains("SPIR-V from the kernel cache") && !t.contains("warning:"),
        "{t}"
    );
    assert_eq!(
        pixels(&d.join("f.png")),
        want,
        "another image from the cache"
    );
    // One byte of the scene data (the entry's last byte) changed: found, rebuilt, same image.
    let mut bad = bytes.clone();
    *bad.last_mut().unwrap() ^= 0x10;
    std::fs::write(&entries[0], &bad).unwrap();
    let o = run(d, &args);
    assert_ok(&o);
    let t = text(&o);
    assert!(
        t.contains("damaged") && t.contains("generated and compiled"),
        "{t}"
    );
    assert_eq!(
        pixels(&d.join("f.png")),
        want,
        "a damaged entry changed the image"
    );
    assert_eq!(
        std::fs::read(&entries[0]).unwrap(),
        bytes,
        "not rebuilt as it was"
    );
}

#[test]
fn a_damaged_pipeline_cache_is_reported_deleted_and_rebuilt() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert_ok(&run(d, &RENDER));
    let want = pixels(&d.join("out.png"));
    let file = d.join(".cache/kernels/pipeline-cache.bin");
    let mut bytes = std::fs::read(&file).unwrap();
    let mid = bytes.len() / 2;
    bytes[mid] ^= 0x5a;
    std::fs::write(&file, &bytes).unwrap();
    let o = run(d, &RENDER);
    assert_ok(&o);
    let t = text(&o);
    assert!(t.contains("pipeline cache") && t.contains("damaged"), "{t}");
    assert_eq!(pixels(&d.join("out.png")), want);
    assert!(file.is_file(), "the pipeline cache was not saved anew");
}

#[test]
fn a_pipeline_cache_of_another_sealed_format_is_replaced_without_a_warning() {
    // What an upgrade finds: the pipeline cache an older sdfmarch sealed (format version 1,
    // a SHA-256 as its checksum) under the same name. Not damage: replaced, nothing said.
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    assert_ok(&run(d, &RENDER));
    let file = d.join(".cache/kernels/pipeline-cache.bin");
    let mut bytes = std::fs::read(&file).unwrap();
    bytes[8..12].copy_from_slice(&1u32.to_le_bytes());
    std::fs::write(&file, &bytes).unwrap();
    let o = run(d, &RENDER);
    assert_ok(&o);
    let t = text(&o);
    assert!(!t.contains("warning:") && !t.contains("damaged"), "{t}");
    let saved = std::fs::read(&file).unwrap();
    assert_eq!(
        saved[8..12],
        sdfmarch::files::sealed::VERSION.to_le_bytes(),
        "not replaced"
    );
}

#[test]
fn an_unusable_cache_folder_means_a_render_without_cache_and_a_warning() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    type Make = fn(&Path) -> PathBuf;
    let cases: [(&str, Make); 5] = [
        // Named as a link to nothing (`create_dir_all` said only "File exists").
        ("the cache folder is a link to nothing", |d| {
            std::os::unix::fs::symlink(d.join("gone"), d.join("dangling")).unwrap();
            d.join("dangling")
        }),
        ("the cache folder is a file", |d| {
            std::fs::write(d.join("cache-file"), b"x").unwrap();
            d.join("cache-file")
        }),
        ("kernels is a file", |d| {
            std::fs::create_dir_all(d.join("c1")).unwrap();
            std::fs::write(d.join("c1/kernels"), b"x").unwrap();
            d.join("c1")
        }),
        ("pipeline-cache.bin is a folder", |d| {
            std::fs::create_dir_all(d.join("c2/kernels/pipeline-cache.bin")).unwrap();
            d.join("c2")
        }),
        // Not writable even for root: as a read-only $HOME in CI.
        ("the cache folder cannot be created", |_| {
            PathBuf::from("/proc/sdfmarch-no-such-cache")
        }),
    ];
    for (what, make) in cases {
        let cache = make(d);
        let o = run_for(
            d,
            &RENDER,
            &[("SDFMARCH_CACHE_DIR", cache.to_str().unwrap())],
            Duration::from_secs(120),
        );
        let t = text(&o);
        assert!(o.status.success(), "{what}: {t}");
        assert!(t.contains("warning:"), "{what}: no warning: {t}");
        if what.contains("link") {
            assert!(
                t.contains("is a link to") && t.contains("which does not exist"),
                "{t}"
            );
        }
        assert!(d.join("out.png").is_file(), "{what}: no image");
        std::fs::remove_file(d.join("out.png")).unwrap();
    }
}

#[test]
fn the_kernel_cache_bound_is_whole_mib_and_a_bad_one_is_refused_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let limit = Duration::from_secs(120);
    for bad in ["lots", "-3", "1.5"] {
        let o = run_for(d, &RENDER, &[("SDFMARCH_CACHE_MAX_MIB", bad)], limit);
        let t = text(&o);
        assert!(!o.status.success(), "{bad}: {t}");
        assert!(
            t.contains("SDFMARCH_CACHE_MAX_MIB") && t.contains(bad),
            "{t}"
        );
        assert!(!t.contains("panicked"), "{t}");
        assert!(!d.join("out.png").exists(), "{bad}: an image");
    }
    // Two scenes under a bound of 0 MiB: each new kernel stays, alone.
    let scene = format!("{}/scenes/primitives.ron", env!("CARGO_MANIFEST_DIR"));
    let mut with_scene = RENDER.to_vec();
    with_scene.push(&scene);
    for args in [&RENDER[..], &with_scene[..]] {
        let o = run_for(d, args, &[("SDFMARCH_CACHE_MAX_MIB", "0")], limit);
        assert!(o.status.success(), "{}", text(&o));
        assert!(!text(&o).contains("warning:"), "{}", text(&o));
        assert_eq!(spirv_entries(d).len(), 1, "{:?}", spirv_entries(d));
    }
    // Unset, the default bound (1 GiB) keeps both.
    let o = run(d, &RENDER);
    assert!(o.status.success(), "{}", text(&o));
    assert_eq!(spirv_entries(d).len(), 2, "{:?}", spirv_entries(d));
}

/// Saves a tuning entry for the seed at 24x16 with `profile --save` and returns the tuning
/// cache file.
fn saved_entry(d: &Path) -> PathBuf {
    let o = run(
        d,
        &[
            "profile",
            "--size",
            "24x16",
            "--workgroups",
            "8x8",
            "--tiles",
            "16x16",
            "--warmup",
            "0",
            "--repeats",
            "1",
            "--save",
            "-o",
            "prof",
        ],
    );
    assert_ok(&o);
    d.join(".cache/tuning.json")
}

#[test]
fn invalid_tuning_entries_are_ignored_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let path = saved_entry(d);
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (workgroup, tile) in [
        ([0, 0], [64, 64]),
        ([100_000, 1], [64, 64]),
        ([8, 8], [1, 1]),
    ] {
        let mut v = saved.clone();
        v["entries"][0]["workgroup"] = serde_json::json!(workgroup);
        v["entries"][0]["tile"] = serde_json::json!(tile);
        std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
        let o = run(d, &RENDER);
        let t = text(&o);
        assert!(o.status.success(), "{workgroup:?} / {tile:?}: {t}");
        assert!(
            t.contains("ignoring the tuning cache entry"),
            "{workgroup:?} / {tile:?} was not refused: {t}"
        );
    }
}

#[test]
fn concurrent_profile_saves_keep_both_entries() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let other = scene_path("primitives.ron");
    let save = |scene: &str| {
        vec![
            "profile".to_string(),
            scene.to_string(),
            "--size".into(),
            "24x16".into(),
            "--workgroups".into(),
            "8x8".into(),
            "--tiles".into(),
            "16x16".into(),
            "--warmup".into(),
            "0".into(),
            "--repeats".into(),
            "1".into(),
            "--save".into(),
            "-o".into(),
            format!("prof-{}", scene.len()),
        ]
    };
    let seed = scene_path("seed.ron");
    let a_args = save(seed.to_str().unwrap());
    let b_args = save(other.to_str().unwrap());
    let a_args: Vec<&str> = a_args.iter().map(String::as_str).collect();
    let b_args: Vec<&str> = b_args.iter().map(String::as_str).collect();
    // A stalls in the middle of its save of tuning.json; B saves meanwhile.
    let (a, _) = start_stalled(d, &a_args, "tuning.json", 2500);
    let b = run(d, &b_args);
    assert_ok(&b);
    let a = wait_bounded(a, Duration::from_secs(120), "the stalled profile");
    assert!(a.status.success(), "{}", text(&a));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join(".cache/tuning.json")).unwrap())
            .unwrap();
    let n = v["entries"].as_array().map_or(0, Vec::len);
    assert_eq!(n, 2, "an entry was lost: {v}");
}
