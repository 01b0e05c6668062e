//! Printing that never panics. `println!` and `eprintln!` panic when their stream cannot be
//! written (`> /dev/full`, `| head` gone, `2>/dev/full`); the commands print through these
//! instead:
//!
//! - [`out!`] writes a line to the standard output and returns an error when it cannot: an
//!   unwritable output is the tool's failure (status 2, `cannot write to the standard output:
//!   …`), a reader that went away (a closed pipe) ends the process quietly with status 141, as a
//!   Unix tool killed by `SIGPIPE` does ([`super::exit::Exit::Closed`]);
//! - [`say!`] writes a line to the standard error and ignores what cannot be said;
//! - [`Lines`] prints a command's summary lines to the standard output, or to the standard
//!   error where the standard output carries an output (`-o -`, `--json -`, `--frame -`),
//!   nothing with `--quiet`, and keeps the first failure for the end of the command, so the
//!   files are written even when the summary cannot be.

use std::cell::RefCell;
use std::fmt;
use std::io::Write as _;

use super::exit::Exit;

/// Writes `args` to the standard output and flushes it (see [`out!`]).
pub fn out_fmt(args: fmt::Arguments) -> anyhow::Result<()> {
    let mut o = std::io::stdout().lock();
    o.write_fmt(args)
        .and_then(|()| o.flush())
        .map_err(stdout_error)
}

/// Writes `text` as it is to the standard output (see [`out!`]).
pub fn out_str(text: &str) -> anyhow::Result<()> {
    out_fmt(format_args!("{text}"))
}

/// Writes `args` to the standard error, ignoring a failure (see [`say!`]).
pub fn say_fmt(args: fmt::Arguments) {
    let _ = std::io::stderr().lock().write_fmt(args);
}

/// Whether an output path is the standard output (`-`, `/dev/stdout`).
pub fn is_stdout(path: &std::path::Path) -> bool {
    sdfmarch::files::destination(path).is_ok_and(|d| d == sdfmarch::files::Destination::Stdout)
}

/// The error of a failed write to the standard output: [`Exit::Closed`] for a closed pipe,
/// else `cannot write to the standard output: …`.
pub fn stdout_error(e: std::io::Error) -> anyhow::Error {
    if e.kind() == std::io::ErrorKind::BrokenPipe {
        Exit::Closed.into()
    } else {
        anyhow::anyhow!("cannot write to the standard output: {e}")
    }
}

/// Writes a line (`format!`'s arguments) to the standard output: `Ok`, or the error to return
/// ([`stdout_error`]).
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::print::out_fmt(format_args!("{}\n", format_args!($($arg)*)))
    };
}

/// Writes a line (`format!`'s arguments) to the standard error, ignoring a failure.
macro_rules! say {
    ($($arg:tt)*) => {
        $crate::cli::print::say_fmt(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub(crate) use {out, say};

/// A command's summary lines: on the standard output, or the standard error where the standard
/// output carries an output the user asked for; none with `--quiet`. The first failure to
/// write the standard output is kept for [`Lines::finish`].
pub struct Lines {
    to_stderr: bool,
    failed: RefCell<Option<anyhow::Error>>,
}

impl Lines {
    /// Summary lines to the standard error when `to_stderr` (the standard output carries an
    /// output), else to the standard output.
    pub fn new(to_stderr: bool) -> Lines {
        Lines {
            to_stderr,
            failed: RefCell::new(None),
        }
    }

    /// Prints one line, unless `--quiet`; a failure of the standard output is kept, later
    /// lines to it are dropped.
    pub fn line(&self, line: &str) {
        if super::quiet::on() {
        } else if self.to_stderr {
            say!("{line}");
        } else {
            self.text(&format!("{line}\n"));
        }
    }

    /// Prints `text` as it is (a table, lines ended), even with `--quiet` (it is the output
    /// asked for): to the standard error when the standard output carries another output.
    pub fn text(&self, text: &str) {
        if self.to_stderr {
            say_fmt(format_args!("{text}"));
            return;
        }
        let mut failed = self.failed.borrow_mut();
        if failed.is_none() {
            *failed = out_str(text).err();
        }
    }

    /// `Ok`, or the first failure to write the standard output.
    pub fn finish(&self) -> anyhow::Result<()> {
        match self.failed.borrow_mut().take() {
            Some(e) => Err(e),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_closed_pipe_is_its_own_exit_and_other_failures_name_the_standard_output() {
        let closed = stdout_error(std::io::ErrorKind::BrokenPipe.into());
        assert_eq!(
            super::super::exit::code(&closed),
            super::super::exit::CLOSED
        );
        let full = stdout_error(std::io::Error::from_raw_os_error(28));
        assert_eq!(super::super::exit::code(&full), super::super::exit::ERROR);
        assert!(
            full.to_string()
                .starts_with("cannot write to the standard output: "),
            "{full}"
        );
    }
}
