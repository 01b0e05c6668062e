//! Files a user can trust, under every other layer: outputs written atomically, caches that
//! carry their own key and checksum, inputs read with a bound, and no temporary left behind by an
//! interrupted process (docs/robustness.md says what is promised and how it is tested).
//!
//! - **Writes** ([`write_with`], [`write_bytes`]): a regular file (or a new one) is written to a
//!   temporary created with `O_EXCL` under a random name in the target's own folder
//!   ([`tempfile::NamedTempFile`]), synced, renamed over the target and the folder synced, so a
//!   reader sees the old file or the new one, never a part, and a link or file planted at a
//!   predictable name is never followed. A symbolic link to a file is followed: the file it
//!   names is replaced, the link stays. `-` and `/dev/stdout` are the standard output; FIFOs,
//!   character devices, sockets, `/dev/stderr`, `/dev/fd/N` and the entries of `/proc` are
//!   written in place, never replaced. [`check_writable`] says before any work whether a write can succeed.
//! - **Interruption**: every temporary file and scratch folder ([`scratch_dir`]) is registered
//!   while it exists; [`remove_pending`] removes them all, for a signal handler (the command
//!   line calls it on SIGINT, SIGTERM and SIGHUP).
//! - **Caches** ([`sealed`]): a stored artefact carries the key it was stored under and a
//!   checksum (BLAKE3) of its bytes, verified on load.
//! - **Reads** ([`read_regular`]): regular files only (a FIFO is refused, never waited on),
//!   at most a given number of bytes.
//! - **Locks** ([`FileLock`]): an exclusive lock for read-modify-write of a shared file.

mod read;
pub mod sealed;

use std::ffi::OsString;
use std::fs::{File, Permissions};
use std::io::{Read, Write};
use std::os::unix::fs::{FileTypeExt, OpenOptionsExt, PermissionsExt};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

pub use read::{read_regular, read_text_limited};

/// Errors of the file layer; each names the path.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// An I/O operation failed.
    #[error("cannot {action} {}: {cause}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done (`write`, `read`, `create a temporary file in`, ...).
        action: &'static str,
        /// The cause (said in the message, so not also given as the error's `source`, which a
        /// chain of causes would print a second time).
        cause: std::io::Error,
    },
    /// A file was expected, a folder was found.
    #[error("{} is a folder, not a file", path.display())]
    Folder {
        /// The path.
        path: PathBuf,
    },
    /// The folder a file would be written into does not exist or is not a folder.
    #[error("cannot write {}: {} {why}", path.display(), folder.display())]
    NoFolder {
        /// The file.
        path: PathBuf,
        /// Its folder.
        folder: PathBuf,
        /// `does not exist` or `is not a folder`.
        why: &'static str,
    },
    /// A symbolic link names nothing.
    #[error("{} is a symbolic link to {}, which does not exist", path.display(), target.display())]
    DanglingLink {
        /// The link.
        path: PathBuf,
        /// What it names.
        target: PathBuf,
    },
    /// An input is not a regular file (a FIFO, a device, a socket, a folder).
    #[error("{} is a {kind}, not a regular file", path.display())]
    NotRegular {
        /// The path.
        path: PathBuf,
        /// What it is.
        kind: &'static str,
    },
    /// An input is larger than the limit.
    #[error(
        "{} is larger than the limit of {} bytes ({} MiB){}",
        path.display(), limit, limit >> 20,
        size.map(|s| format!(": it has {s} bytes")).unwrap_or_default()
    )]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// Its size, when known before reading.
        size: Option<u64>,
        /// The limit in bytes.
        limit: u64,
    },
}

/// Result of the file layer.
pub type Result<T, E = FileError> = std::result::Result<T, E>;

fn io_err<'a>(
    path: &'a Path,
    action: &'static str,
) -> impl FnOnce(std::io::Error) -> FileError + 'a {
    move |cause| FileError::Io {
        path: path.to_path_buf(),
        action,
        cause,
    }
}

/// Where a write of a path goes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Destination {
    /// The standard output (`-`, `/dev/stdout`).
    Stdout,
    /// A FIFO, device, socket, `/dev/stderr`, `/dev/fd/N` or an entry of `/proc`: opened and
    /// written in place.
    InPlace(PathBuf),
    /// A regular file, new or replaced atomically: the file itself (a link followed).
    Replace(PathBuf),
}

/// What a file type is called in messages.
pub fn kind_name(t: std::fs::FileType) -> &'static str {
    if t.is_dir() {
        "folder"
    } else if t.is_fifo() {
        "FIFO (named pipe)"
    } else if t.is_char_device() {
        "character device"
    } else if t.is_block_device() {
        "block device"
    } else if t.is_socket() {
        "socket"
    } else if t.is_symlink() {
        "symbolic link"
    } else {
        "regular file"
    }
}

/// Where a write of `path` goes, or why it cannot: a folder, a dangling link or a missing
/// folder is an error. Looks at the file system only; creates nothing.
pub fn destination(path: &Path) -> Result<Destination> {
    if path.as_os_str() == "-" || path == Path::new("/dev/stdout") {
        return Ok(Destination::Stdout);
    }
    if path.as_os_str().is_empty() {
        return Err(FileError::Io {
            path: path.into(),
            action: "write",
            cause: std::io::Error::new(std::io::ErrorKind::InvalidInput, "empty path"),
        });
    }
    // `new.png/` names a folder: no file can be written there (found before any work, not by
    // the rename after it).
    if std::os::unix::ffi::OsStrExt::as_bytes(path.as_os_str()).ends_with(b"/") {
        return Err(FileError::Io {
            path: path.into(),
            action: "write",
            cause: std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "a name ending in '/' is a folder's: give a file name",
            ),
        });
    }
    // `/dev/stderr`, `/dev/fd/N` and `/proc/...` name open files of this process (or the
    // kernel's): written in place even when they are regular files.
    let special = path.starts_with("/proc")
        || path.starts_with("/dev/fd")
        || path == Path::new("/dev/stderr");
    match std::fs::symlink_metadata(path) {
        Err(e)
            if matches!(
                e.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
            ) =>
        {
            let folder = parent(path);
            match std::fs::metadata(&folder) {
                Ok(m) if m.is_dir() => Ok(Destination::Replace(path.to_path_buf())),
                Ok(_) => Err(FileError::NoFolder {
                    path: path.into(),
                    folder,
                    why: "is not a folder",
                }),
                Err(_) => Err(FileError::NoFolder {
                    path: path.into(),
                    folder,
                    why: "does not exist",
                }),
            }
        }
        Err(e) => Err(io_err(path, "look at")(e)),
        Ok(link) => {
            let meta = match std::fs::metadata(path) {
                Ok(m) => m,
                Err(e) if e.kind() == std::io::ErrorKind::NotFound && link.is_symlink() => {
                    return Err(FileError::DanglingLink {
                        path: path.into(),
                        target: std::fs::read_link(path).unwrap_or_default(),
                    });
                }
                Err(e) => return Err(io_err(path, "look at")(e)),
            };
            if meta.is_dir() {
                Err(FileError::Folder { path: path.into() })
            } else if !meta.is_file() || special {
                Ok(Destination::InPlace(path.to_path_buf()))
            } else if link.is_symlink() {
                let real = std::fs::canonicalize(path).map_err(io_err(path, "resolve"))?;
                Ok(Destination::Replace(real))
            } else {
                Ok(Destination::Replace(path.to_path_buf()))
            }
        }
    }
}

/// The folder of a file path (`.` for a bare name).
pub fn parent(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf()
}

/// Checks, before any work, that a write of `path` can succeed: its [`destination`] is valid
/// and, for a regular file, its folder takes a new file (a private temporary is created and
/// removed; nothing at a predictable name is touched).
pub fn check_writable(path: &Path) -> Result<()> {
    if let Destination::Replace(target) = destination(path)? {
        Temp::new_in(&parent(&target), &target)?;
    }
    Ok(())
}

/// Checks that `dir` is, or can become, a folder of new files: an existing folder must take a
/// new file; a missing one needs its nearest existing ancestor to be a folder that takes one.
pub fn check_folder_writable(dir: &Path) -> Result<()> {
    let mut probe = dir.to_path_buf();
    loop {
        match std::fs::metadata(&probe) {
            Ok(m) if m.is_dir() => break,
            Ok(_) => {
                return Err(FileError::NoFolder {
                    path: dir.into(),
                    folder: probe,
                    why: "is not a folder",
                });
            }
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::NotFound | std::io::ErrorKind::NotADirectory
                ) =>
            {
                let up = parent(&probe);
                if up == probe || probe.parent().is_none() {
                    return Err(io_err(dir, "create the folder")(e));
                }
                probe = up;
            }
            Err(e) => return Err(io_err(dir, "look at")(e)),
        }
    }
    tempfile::Builder::new()
        .prefix(".sdfmarch-check-")
        .tempfile_in(&probe)
        .map(drop)
        .map_err(io_err(dir, "create files in"))
}

/// The temporaries and scratch folders of this process that exist now (removed by
/// [`remove_pending`]).
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

fn register(path: &Path) {
    pending().push(path.to_path_buf());
}

fn unregister(list: &mut Vec<PathBuf>, path: &Path) {
    if let Some(i) = list.iter().position(|p| p == path) {
        list.swap_remove(i);
    }
}

/// Removes every temporary file and scratch folder this process has open now and returns how
/// many there were: for a signal handler, before the process ends. A rename in progress
/// finishes first (it holds the same lock), so a target is either complete or untouched.
pub fn remove_pending() -> usize {
    let mut list = pending();
    for p in list.iter() {
        if p.is_dir() {
            let _ = std::fs::remove_dir_all(p);
        } else {
            let _ = std::fs::remove_file(p);
        }
    }
    let n = list.len();
    list.clear();
    n
}

/// Test hook: with this variable set to `NAME:MS`, a write of a file named `NAME` stalls `MS`
/// milliseconds after its temporary is complete and before the rename, saying so on stderr
/// (`tests/adversarial` interrupts or races it there, deterministically).
pub const STALL_ENV: &str = "SDFMARCH_STALL_BEFORE_RENAME";

fn stall_hook(tmp: &Path, target: &Path) {
    let Some(spec) = std::env::var_os(STALL_ENV) else {
        return;
    };
    let spec = spec.to_string_lossy();
    let Some((name, ms)) = spec.rsplit_once(':') else {
        return;
    };
    if target.file_name().is_some_and(|n| n == name)
        && let Ok(ms) = ms.parse::<u64>()
    {
        let _ = writeln!(
            std::io::stderr(),
            "stalling {ms} ms before renaming {}",
            tmp.display()
        );
        std::thread::sleep(std::time::Duration::from_millis(ms));
    }
}

/// A registered private temporary file beside a target.
struct Temp {
    file: Option<tempfile::NamedTempFile>,
    path: PathBuf,
}

impl Temp {
    /// A temporary in `dir` named `.NAME.XXXXXX.tmp.EXT` after `target` (the extension last,
    /// for encoders that look at it), created with `O_EXCL`, mode 0666 less the umask.
    fn new_in(dir: &Path, target: &Path) -> Result<Temp> {
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let ext = target
            .extension()
            .map(|e| format!(".tmp.{}", e.to_string_lossy()))
            .unwrap_or_else(|| ".tmp".into());
        let prefix = format!(".{name}.");
        let file = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(&ext)
            .permissions(Permissions::from_mode(0o666))
            .tempfile_in(dir)
            .map_err(io_err(dir, "create a temporary file in"))?;
        let path = file.path().to_path_buf();
        register(&path);
        Ok(Temp {
            file: Some(file),
            path,
        })
    }

    /// Syncs the temporary, gives it the mode of the file it replaces (if any), renames it over
    /// `target` and syncs the folder.
    fn persist(mut self, target: &Path) -> Result<()> {
        let file = self.file.take().expect("a temporary is persisted once");
        file.as_file().sync_all().map_err(io_err(target, "sync"))?;
        if let Ok(old) = std::fs::metadata(target) {
            let _ = std::fs::set_permissions(&self.path, old.permissions());
        }
        stall_hook(&self.path, target);
        let mut list = pending();
        let renamed = file.persist(target);
        unregister(&mut list, &self.path);
        drop(list);
        renamed.map_err(|e| io_err(target, "write")(e.error))?;
        sync_folder(&parent(target));
        Ok(())
    }
}

impl Drop for Temp {
    fn drop(&mut self) {
        let mut list = pending();
        // The NamedTempFile (when not persisted) removes the file as it drops.
        self.file.take();
        unregister(&mut list, &self.path);
    }
}

/// Syncs a folder's entries (after a rename into it). File systems that cannot sync a folder
/// are no error.
fn sync_folder(dir: &Path) {
    if let Ok(f) = File::open(dir) {
        let _ = f.sync_all();
    }
}

/// Opens a file written in place (a FIFO, a device): for writing, without creating it.
fn open_in_place(path: &Path) -> Result<File> {
    std::fs::OpenOptions::new()
        .write(true)
        .truncate(true)
        .open(path)
        .map_err(io_err(path, "open for writing"))
}

/// Writes `path` by `f`, which writes the file it is given by path (an encoder that picks its
/// format by the extension, kept last): to a private temporary renamed into place for a regular
/// file, or to a temporary in the system's temporary folder then copied into the standard
/// output or a special file. On an error of `f` the target is untouched and nothing is left.
pub fn write_with(
    path: &Path,
    f: impl FnOnce(&Path) -> std::result::Result<(), String>,
) -> Result<()> {
    let failed = |message: String| FileError::Io {
        path: path.to_path_buf(),
        action: "write",
        cause: std::io::Error::other(message),
    };
    match destination(path)? {
        Destination::Replace(target) => {
            let tmp = Temp::new_in(&parent(&target), &target)?;
            f(&tmp.path).map_err(failed)?;
            tmp.persist(&target)
        }
        dest => {
            let tmp = Temp::new_in(&std::env::temp_dir(), path)?;
            f(&tmp.path).map_err(failed)?;
            let mut written = File::open(&tmp.path).map_err(io_err(&tmp.path, "read"))?;
            copy_into(&dest, path, &mut written)
        }
    }
}

/// Whether a write to the standard output met a closed pipe (its reader went away): the
/// command line then ends quietly, however the error was wrapped on its way up.
static STDOUT_CLOSED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether an output written to the standard output (`-`, `/dev/stdout`) failed because its
/// reader went away (a closed pipe, `| head`).
pub fn stdout_closed() -> bool {
    STDOUT_CLOSED.load(std::sync::atomic::Ordering::Relaxed)
}

/// Copies `from` into the standard output or a special file.
fn copy_into(dest: &Destination, path: &Path, from: &mut dyn Read) -> Result<()> {
    let mut sink: Box<dyn Write> = match dest {
        Destination::Stdout => Box::new(std::io::stdout().lock()),
        Destination::InPlace(p) => Box::new(open_in_place(p)?),
        Destination::Replace(_) => unreachable!("replaced files are renamed into place"),
    };
    let copied = std::io::copy(from, &mut sink).and_then(|_| sink.flush());
    if let Err(e) = &copied
        && *dest == Destination::Stdout
        && e.kind() == std::io::ErrorKind::BrokenPipe
    {
        STDOUT_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
    }
    copied.map_err(io_err(path, "write"))
}

/// Writes `bytes` to `path` (see [`write_with`]).
pub fn write_bytes(path: &Path, bytes: &[u8]) -> Result<()> {
    match destination(path)? {
        Destination::Replace(target) => {
            let mut tmp = Temp::new_in(&parent(&target), &target)?;
            let file = tmp.file.as_mut().expect("a fresh temporary");
            file.write_all(bytes).map_err(io_err(&target, "write"))?;
            tmp.persist(&target)
        }
        dest => copy_into(&dest, path, &mut &bytes[..]),
    }
}

/// A private scratch folder (mode 0700, random name, in the system's temporary folder),
/// registered for [`remove_pending`] and removed when dropped.
#[derive(Debug)]
pub struct ScratchDir {
    dir: Option<tempfile::TempDir>,
    path: PathBuf,
}

impl ScratchDir {
    /// The folder.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for ScratchDir {
    fn drop(&mut self) {
        let mut list = pending();
        self.dir.take();
        unregister(&mut list, &self.path);
    }
}

/// Makes a [`ScratchDir`] named `PREFIX-XXXXXX`.
pub fn scratch_dir(prefix: &str) -> Result<ScratchDir> {
    let tmp = std::env::temp_dir();
    let dir = tempfile::Builder::new()
        .prefix(&format!("{prefix}-"))
        .permissions(Permissions::from_mode(0o700))
        .tempdir_in(&tmp)
        .map_err(io_err(&tmp, "create a scratch folder in"))?;
    let path = dir.path().to_path_buf();
    register(&path);
    Ok(ScratchDir {
        dir: Some(dir),
        path,
    })
}

/// An exclusive lock on a lock file, held until dropped (`flock`; other processes that take it
/// wait).
#[derive(Debug)]
pub struct FileLock {
    _file: File,
}

impl FileLock {
    /// Takes the lock of `path`'s lock file `PATH.lock` (created if missing, never through a
    /// symbolic link), waiting for another holder.
    pub fn exclusive(path: &Path) -> Result<FileLock> {
        let mut name: OsString = path.as_os_str().to_owned();
        name.push(".lock");
        let lock = PathBuf::from(name);
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .custom_flags(rustix::fs::OFlags::NOFOLLOW.bits() as i32)
            .mode(0o666)
            .open(&lock)
            .map_err(io_err(&lock, "open the lock file"))?;
        rustix::fs::flock(&file, rustix::fs::FlockOperation::LockExclusive)
            .map_err(|e| io_err(&lock, "lock")(e.into()))?;
        Ok(FileLock { _file: file })
    }
}

#[cfg(test)]
mod tests;
