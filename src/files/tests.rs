use std::os::unix::fs::{FileTypeExt, PermissionsExt};

use super::*;

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

fn mkfifo(path: &Path) {
    let ok = std::process::Command::new("mkfifo")
        .arg(path)
        .status()
        .unwrap()
        .success();
    assert!(ok, "mkfifo {}", path.display());
}

#[test]
fn destinations_follow_links_to_files_and_keep_special_files() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = d.join("a.png");
    std::fs::write(&file, b"old").unwrap();
    std::os::unix::fs::symlink(&file, d.join("link.png")).unwrap();
    std::os::unix::fs::symlink(d.join("missing"), d.join("dangling.png")).unwrap();
    std::fs::create_dir(d.join("folder.png")).unwrap();
    let real = std::fs::canonicalize(&file).unwrap();
    assert_eq!(destination(Path::new("-")).unwrap(), Destination::Stdout);
    assert_eq!(
        destination(&file).unwrap(),
        Destination::Replace(file.clone())
    );
    assert_eq!(
        destination(&d.join("link.png")).unwrap(),
        Destination::Replace(real)
    );
    assert_eq!(
        destination(Path::new("/dev/null")).unwrap(),
        Destination::InPlace("/dev/null".into())
    );
    let e = destination(&d.join("folder.png")).unwrap_err().to_string();
    assert!(e.contains("is a folder"), "{e}");
    let e = destination(&d.join("dangling.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not exist"), "{e}");
    let e = destination(&d.join("no/such/x.png"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("does not exist"), "{e}");
    let e = destination(&file.join("x.png")).unwrap_err().to_string();
    assert!(e.contains("is not a folder"), "{e}");
    // A name ending in '/' is a folder's, new or not: refused before any work.
    for p in [d.join("new.png/"), d.join("folder.png/")] {
        let e = destination(&p).unwrap_err().to_string();
        assert!(e.contains("ending in '/'"), "{e}");
        assert!(check_writable(&p).is_err(), "{}", p.display());
    }
}

#[test]
fn a_write_through_a_link_replaces_the_file_and_keeps_the_link_and_the_mode() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let file = d.join("a.json");
    std::fs::write(&file, b"old").unwrap();
    std::fs::set_permissions(&file, Permissions::from_mode(0o640)).unwrap();
    let link = d.join("link.json");
    std::os::unix::fs::symlink(&file, &link).unwrap();
    write_bytes(&link, b"new").unwrap();
    assert!(std::fs::symlink_metadata(&link).unwrap().is_symlink());
    assert_eq!(std::fs::read(&file).unwrap(), b"new");
    let mode = std::fs::metadata(&file).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o640);
    assert_eq!(names(d), ["a.json", "link.json"]);
    // A new file gets 0666 less the umask, not the temporary's 0600.
    write_bytes(&d.join("b.json"), b"x").unwrap();
    let mode = std::fs::metadata(d.join("b.json"))
        .unwrap()
        .permissions()
        .mode()
        & 0o777;
    assert!(mode & 0o044 != 0 || mode == 0o600, "mode {mode:o}");
}

#[test]
fn a_fifo_is_written_in_place_never_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("pipe.png");
    mkfifo(&fifo);
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(&fifo).unwrap())
    };
    write_with(&fifo, |tmp| {
        std::fs::write(tmp, b"through the pipe").map_err(|e| e.to_string())
    })
    .unwrap();
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo(),
        "the FIFO was replaced"
    );
    assert_eq!(reader.join().unwrap(), b"through the pipe");
    assert_eq!(names(dir.path()), ["pipe.png"]);
}

#[test]
fn a_failed_write_leaves_the_old_file_and_no_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("out.png");
    std::fs::write(&path, b"the previous image").unwrap();
    let err = write_with(&path, |tmp| {
        std::fs::write(tmp, b"half an ima").unwrap();
        Err("encoder failed".into())
    })
    .unwrap_err();
    assert!(err.to_string().contains("encoder failed"), "{err}");
    assert_eq!(std::fs::read(&path).unwrap(), b"the previous image");
    assert_eq!(names(dir.path()), ["out.png"]);
    assert!(pending().iter().all(|p| !p.starts_with(dir.path())));
}

#[test]
fn scratch_folders_are_private_and_removed_on_drop_or_by_remove_pending() {
    let s = scratch_dir("sdfmarch-test").unwrap();
    let path = s.path().to_path_buf();
    let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
    assert_eq!(mode, 0o700);
    std::fs::write(path.join("job.json"), b"{}").unwrap();
    assert!(pending().contains(&path));
    drop(s);
    assert!(!path.exists());
    assert!(!pending().contains(&path));
}

#[test]
fn reads_refuse_fifos_devices_folders_and_large_files_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("scene.ron");
    mkfifo(&fifo);
    let e = read_regular(&fifo, 100).unwrap_err().to_string();
    assert!(e.contains("scene.ron is a FIFO"), "{e}");
    let e = read_regular(Path::new("/dev/zero"), 100)
        .unwrap_err()
        .to_string();
    assert!(e.contains("/dev/zero is a character device"), "{e}");
    let e = read_regular(dir.path(), 100).unwrap_err().to_string();
    assert!(e.contains("is a folder"), "{e}");
    let big = dir.path().join("big.ron");
    std::fs::write(&big, vec![b' '; 101]).unwrap();
    let e = read_regular(&big, 100).unwrap_err().to_string();
    assert!(e.contains("larger than the limit of 100 bytes"), "{e}");
    assert_eq!(read_regular(&big, 101).unwrap().len(), 101);
}

#[test]
fn a_lock_is_exclusive_between_holders() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("tuning.json");
    let held = FileLock::exclusive(&path).unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    let other = {
        let path = path.clone();
        std::thread::spawn(move || {
            let _l = FileLock::exclusive(&path).unwrap();
            tx.send(()).unwrap();
        })
    };
    assert!(
        rx.recv_timeout(std::time::Duration::from_millis(200))
            .is_err(),
        "a second holder got the lock while it was held"
    );
    drop(held);
    rx.recv_timeout(std::time::Duration::from_secs(10))
        .expect("the lock is free once dropped");
    other.join().unwrap();
}

#[test]
fn concurrent_writers_of_one_target_never_share_a_temporary() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("pipeline-cache.bin");
    let writers: Vec<_> = (0..4u8)
        .map(|i| {
            let path = path.clone();
            std::thread::spawn(move || {
                for _ in 0..50 {
                    write_bytes(&path, &[i; 4096]).unwrap();
                }
            })
        })
        .collect();
    for w in writers {
        w.join().unwrap();
    }
    // Whole files only, and nothing left beside them.
    let bytes = std::fs::read(&path).unwrap();
    assert_eq!(bytes.len(), 4096);
    assert!(bytes.iter().all(|&b| b == bytes[0]));
    assert_eq!(names(dir.path()), ["pipeline-cache.bin"]);
}
