//! Items 2, 3, 7 and 8: scratch folders that cannot be planted, temporaries that never follow
//! a link, special files written in place, `-` as the standard output, interrupted writes that
//! leave nothing, and every output checked before any rendering.

use std::os::unix::fs::FileTypeExt;
use std::os::unix::process::ExitStatusExt;

use sdfmarch::frame::output;

use super::*;

fn mkfifo(path: &Path) {
    let ok = Command::new("mkfifo").arg(path).status().unwrap().success();
    assert!(ok, "mkfifo {}", path.display());
}

fn tiny_frame() -> sdfmarch::frame::Frame {
    sdfmarch::cpu::render(
        &sdfmarch::scene::Scene::seed(),
        8,
        6,
        sdfmarch::Precision::F32,
        &|_| {},
    )
}

/// The process id the kernel hands out last.
fn last_pid() -> u32 {
    std::fs::read_to_string("/proc/sys/kernel/ns_last_pid")
        .unwrap()
        .trim()
        .parse()
        .unwrap()
}

#[test]
fn compare_never_uses_a_scratch_folder_someone_planted() {
    let dir = tempfile::tempdir().unwrap();
    let tmp = dir.path().join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    let victim = dir.path().join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    // The folders `compare` used to take, for the process ids it can get next, each with a
    // job.json that links to the victim.
    let from = last_pid() + 1;
    for pid in from..from + 3000 {
        let f = tmp.join(format!("sdfmarch-compare-{pid}-0"));
        std::fs::create_dir(&f).unwrap();
        std::os::unix::fs::symlink(&victim, f.join("job.json")).unwrap();
    }
    let planted = names(&tmp);
    let o = run_for(
        dir.path(),
        &[
            "compare",
            "--size",
            "8x6",
            "--side",
            "cpu",
            "--side",
            "env:SDFMARCH_T=1:cpu",
            "-o",
            "cmp",
        ],
        &[("TMPDIR", tmp.to_str().unwrap())],
        Duration::from_secs(120),
    );
    assert_ok(&o);
    assert_eq!(
        std::fs::read(&victim).unwrap(),
        b"precious",
        "written through a link"
    );
    assert_eq!(
        names(&tmp),
        planted,
        "a scratch folder was left or a planted one changed"
    );
}

#[test]
fn planted_links_at_the_old_temporary_names_are_never_followed() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let victim = d.join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    let pid = std::process::id();
    // The names writes used to go through: `.NAME.PID.tmp.EXT`, `NAME.PID.partial`.
    for name in [
        format!(".out.png.{pid}.tmp.png"),
        format!(".out.json.{pid}.tmp.json"),
        format!("frame.bin.{pid}.partial"),
    ] {
        std::os::unix::fs::symlink(&victim, d.join(name)).unwrap();
    }
    let frame = tiny_frame();
    output::check_writable(&d.join("out.png")).unwrap();
    output::write_image(&frame, 1.5, &d.join("out.png")).unwrap();
    output::write_file_atomic(&d.join("out.json"), b"{}").unwrap();
    sdfmarch::frame::codec::write_frame_file(&frame, &d.join("frame.bin")).unwrap();
    assert_eq!(
        std::fs::read(&victim).unwrap(),
        b"precious",
        "written through a link"
    );
    assert_eq!(pixels(&d.join("out.png")).len(), 8 * 6 * 3);
    assert_eq!(std::fs::read(d.join("out.json")).unwrap(), b"{}");
}

#[test]
fn the_pipeline_cache_never_writes_through_a_fixed_temporary_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let victim = d.join("victim.txt");
    std::fs::write(&victim, b"precious").unwrap();
    let kernels = d.join(".cache/kernels");
    std::fs::create_dir_all(&kernels).unwrap();
    std::os::unix::fs::symlink(&victim, kernels.join("pipeline-cache.bin.tmp")).unwrap();
    let o = run(d, &["render", "--size", "8x6", "-o", "out.png"]);
    assert_ok(&o);
    assert!(!text(&o).contains("warning:"), "{}", text(&o));
    assert_eq!(
        std::fs::read(&victim).unwrap(),
        b"precious",
        "written through a link"
    );
    assert!(kernels.join("pipeline-cache.bin").is_file());
}

#[test]
fn special_files_are_written_in_place_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let frame = tiny_frame();
    // A link to a character device stays a link to it.
    let null = d.join("null.png");
    std::os::unix::fs::symlink("/dev/null", &null).unwrap();
    output::write_image(&frame, 1.5, &null).unwrap();
    assert!(
        std::fs::symlink_metadata(&null).unwrap().is_symlink(),
        "the link to /dev/null was replaced by a file"
    );
    // A FIFO stays a FIFO and its reader gets the image.
    let fifo = d.join("pipe.png");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    output::write_image(&frame, 1.5, &fifo).unwrap();
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo(),
        "the FIFO was replaced by a file"
    );
    let got = reader.join().unwrap();
    assert_eq!(&got[1..4], b"PNG", "the reader got no PNG");
    assert_eq!(names(d), ["null.png", "pipe.png"]);
}

#[test]
fn a_dash_is_the_standard_output() {
    let dir = tempfile::tempdir().unwrap();
    let o = run(
        dir.path(),
        &["render", "--backend", "cpu", "--size", "8x6", "-o", "-"],
    );
    assert_ok(&o);
    assert_eq!(&o.stdout[1..4], b"PNG", "{}", text(&o));
    let img = image::load_from_memory(&o.stdout).unwrap();
    assert_eq!((img.width(), img.height()), (8, 6));
    assert!(String::from_utf8_lossy(&o.stderr).contains("Mrays/s"));
    assert!(names(dir.path()).iter().all(|n| n == ".cache"));
}

#[test]
fn a_signal_during_the_write_leaves_the_old_output_and_no_temporary() {
    // SIGTERM, SIGINT.
    for signal in [15, 2] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        std::fs::write(d.join("out.exr"), b"the previous image").unwrap();
        let args = [
            "render",
            "--backend",
            "cpu",
            "--size",
            "16x12",
            "-o",
            "out.exr",
        ];
        let (child, _) = start_stalled(d, &args, "out.exr", 30_000);
        kill(child.id(), signal);
        let o = wait_bounded(child, Duration::from_secs(20), "the interrupted render");
        assert_eq!(
            o.status.signal(),
            Some(signal),
            "{:?}: {}",
            o.status,
            text(&o)
        );
        assert_eq!(
            names(d),
            ["out.exr"],
            "signal {signal}: a temporary was left"
        );
        assert_eq!(
            std::fs::read(d.join("out.exr")).unwrap(),
            b"the previous image"
        );
    }
}

/// `kill -SIGNAL PID`.
fn kill(pid: u32, signal: i32) {
    let ok = Command::new("kill")
        .arg(format!("-{signal}"))
        .arg(pid.to_string())
        .status()
        .unwrap()
        .success();
    assert!(ok, "kill -{signal} {pid}");
}

#[test]
fn every_output_is_checked_before_any_rendering() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("folder.png")).unwrap();
    std::fs::create_dir(d.join("out.depth.png")).unwrap();
    std::fs::write(d.join("a-file"), b"x").unwrap();
    std::fs::create_dir(d.join("prof.csv")).unwrap();
    // Each would fail to render at all (no device 99, no such side): the error must be the
    // output's, found first.
    let cases: [(&[&str], &str); 6] = [
        (
            &["render", "--device", "99", "-o", "folder.png"],
            "folder.png is a folder",
        ),
        (
            &[
                "render", "--device", "99", "-o", "out.png", "--aov", "depth",
            ],
            "out.depth.png is a folder",
        ),
        (
            &[
                "compare",
                "--side",
                "vulkan:99",
                "--side",
                "cpu",
                "-o",
                "a-file",
            ],
            "a-file is not a folder",
        ),
        (
            &[
                "compare",
                "--side",
                "vulkan:99",
                "--side",
                "cpu",
                "-o",
                "/proc/sdfmarch/out",
            ],
            "/proc/sdfmarch/out",
        ),
        (
            &["profile", "--device", "99", "-o", "prof"],
            "prof.csv is a folder",
        ),
        (
            &["tradeoff", "--device", "99", "-o", "prof"],
            "prof.csv is a folder",
        ),
    ];
    for (args, needle) in cases {
        let o = run(d, args);
        assert_error(&o, &[needle]);
        assert!(
            !text(&o).contains("no Vulkan device matches"),
            "{args:?} rendered first: {}",
            text(&o)
        );
    }
}

#[test]
fn outputs_that_share_the_standard_output_or_a_file_or_end_in_a_slash_are_refused_first() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::create_dir(d.join("sub")).unwrap();
    let r = |extra: &[&'static str]| -> Vec<&'static str> {
        let mut v = vec!["render", "--device", "99", "--size", "16x12"];
        v.extend_from_slice(extra);
        v
    };
    // Each would fail to render at all (no device 99): the error must be the outputs', found
    // before any work, naming both flags.
    let cases: Vec<(Vec<&str>, &[&str])> = vec![
        (r(&["-o", "new.png/"]), &["new.png/", "ending in '/'"]),
        (
            r(&["-o", "ok.png", "--json", "new.json/"]),
            &["--json", "new.json/"],
        ),
        (
            r(&["-o", "ok.png", "--frame", "f.frame/"]),
            &["--frame", "f.frame/"],
        ),
        (
            r(&["-o", "-", "--frame", "-"]),
            &["-o -", "--frame -", "standard output"],
        ),
        (
            r(&["-o", "c.png", "--frame", "-", "--json", "-"]),
            &["--json -", "--frame -", "standard output"],
        ),
        (
            r(&["-o", "/dev/stdout", "--json", "-"]),
            &["-o /dev/stdout", "--json -", "standard output"],
        ),
        (
            r(&["-o", "x.png", "--json", "x.png"]),
            &["-o x.png", "--json x.png", "the same file"],
        ),
        (
            r(&["-o", "y.png", "--frame", "y.png"]),
            &["-o y.png", "--frame y.png", "the same file"],
        ),
        (
            r(&["--frame", "f.frame", "--json", "f.frame"]),
            &["--json f.frame", "--frame f.frame", "the same file"],
        ),
        (
            r(&["-o", "k.png", "--aov", "depth", "--json", "k.depth.png"]),
            &["--aov depth", "--json k.depth.png", "the same file"],
        ),
        (
            r(&["-o", "sub/k.png", "--json", "sub/../sub/k.png"]),
            &["-o sub/k.png", "--json sub/../sub/k.png", "the same file"],
        ),
    ];
    for (args, needles) in &cases {
        let o = run(d, args);
        assert_error(&o, needles);
        assert!(
            !text(&o).contains("no Vulkan device matches"),
            "{args:?} rendered first: {}",
            text(&o)
        );
    }
    assert_eq!(names(d), ["sub"], "nothing was written");
    assert!(names(&d.join("sub")).is_empty());
    // Two outputs to /dev/null are not the same file.
    let o = run(
        d,
        &[
            "render",
            "--backend",
            "cpu",
            "--size",
            "16x12",
            "-o",
            "/dev/null",
            "--json",
            "/dev/null",
        ],
    );
    assert_ok(&o);
}

#[test]
fn with_an_output_on_the_standard_output_the_text_goes_to_stderr() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // render --frame -: the frame alone on stdout, the summary on stderr.
    let o = run(
        d,
        &[
            "render",
            "--backend",
            "cpu",
            "--size",
            "16x12",
            "-o",
            "c.png",
            "--frame",
            "-",
        ],
    );
    assert_ok(&o);
    assert!(o.stdout.starts_with(b"SDFMFRM"), "{}", text(&o));
    assert!(!String::from_utf8_lossy(&o.stdout).contains("Mrays/s"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("Mrays/s"));
    // probe and stability --json -: the JSON alone on stdout, the table on stderr.
    for args in [
        &["probe", "--json", "-"][..],
        &[
            "stability",
            "--cpu-only",
            "--size",
            "16x12",
            "--case",
            "stiff/twist_l20",
            "--json",
            "-",
        ],
    ] {
        let o = run(d, args);
        assert_ok(&o);
        let json: Result<serde_json::Value, _> = serde_json::from_slice(&o.stdout);
        assert!(
            json.is_ok(),
            "{args:?}: stdout is not JSON alone: {}",
            text(&o)
        );
        assert!(!o.stderr.is_empty(), "{args:?}: the table goes to stderr");
    }
}
