//! `--quiet`: the commands' progress bars, notes, warnings and summaries on the standard error
//! are silenced by pointing file descriptor 2 at `/dev/null` for the command's run; errors still
//! reach the terminal, because [`loud`] gives the original standard error back before `main`
//! prints one (and before a validation verdict that exits with status 3). Output the user asked
//! for (`-o -`, `--json -`, `info --emit`, tables on the standard output) is unaffected, except
//! `render`'s summary line, which [`on`] silences.

use std::os::fd::OwnedFd;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);
static SAVED: Mutex<Option<OwnedFd>> = Mutex::new(None);

/// Whether `--quiet` was given.
pub fn on() -> bool {
    QUIET.load(Ordering::Relaxed)
}

/// Turns quiet mode on: the standard error goes to `/dev/null` until [`loud`].
pub fn silence() -> std::io::Result<()> {
    QUIET.store(true, Ordering::Relaxed);
    let saved = rustix::io::dup(rustix::stdio::stderr())?;
    let null = std::fs::OpenOptions::new().write(true).open("/dev/null")?;
    rustix::stdio::dup2_stderr(&null)?;
    *SAVED.lock().unwrap_or_else(|p| p.into_inner()) = Some(saved);
    Ok(())
}

/// Gives the standard error back (for an error message); does nothing when not silenced.
pub fn loud() {
    if let Some(fd) = SAVED.lock().unwrap_or_else(|p| p.into_inner()).take() {
        let _ = rustix::stdio::dup2_stderr(&fd);
    }
}
