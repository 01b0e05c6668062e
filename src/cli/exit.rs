//! The exit status of every command, one scheme for all of them:
//!
//! | status | meaning |
//! |---|---|
//! | 0 | done; every check passed (or none was asked for) |
//! | 1 | a check failed: a threshold (`compare`), a property (`stability --check`), a target (`bench --check`), a configuration that drew another image or did not compute pixels (`profile`), a builtin out of spec (`probe --check`) |
//! | 2 | the tool failed: bad arguments or input, a device that cannot render, an unwritable output |
//! | 3 | the Vulkan validation layer reported warnings or errors (or Vulkan objects leaked), with validation on |
//! | 141 | the reader of the standard output went away (a closed pipe, `\| head`): the process ends quietly, as a Unix tool killed by `SIGPIPE` (128 + 13) does |
//!
//! A command signals 1, 3 and 141 by returning [`Exit`] inside its `anyhow::Error`; [`code`]
//! maps an error to its status, and any other error is 2 (clap's usage errors are 2 as well).
//! A write of an output to the standard output (`-o -`, `--json -`) that meets a closed pipe
//! is 141 too ([`closed`]).

/// A check failed.
pub const CHECK_FAILED: i32 = 1;
/// The tool failed.
pub const ERROR: i32 = 2;
/// The validation layer reported problems.
pub const VALIDATION: i32 = 3;
/// The standard output's reader went away (128 + `SIGPIPE`).
pub const CLOSED: i32 = 141;

/// An outcome that is not a failure of the tool: the message is printed after `error: `.
#[derive(Debug, thiserror::Error)]
pub enum Exit {
    /// A check the command makes failed (status 1).
    #[error("{0}")]
    CheckFailed(String),
    /// The validation layer reported warnings or errors (status 3).
    #[error("{0}")]
    Validation(String),
    /// The standard output is a pipe whose reader went away (status 141, said by nothing).
    #[error("the standard output was closed")]
    Closed,
}

/// Whether `e` is a closed standard output: [`Exit::Closed`], or an output written to the
/// standard output (`-o -`, `--json -`, `--frame -`) that met a closed pipe
/// ([`sdfmarch::files::stdout_closed`]).
pub fn closed(e: &anyhow::Error) -> bool {
    sdfmarch::files::stdout_closed()
        || e.chain()
            .any(|c| matches!(c.downcast_ref::<Exit>(), Some(Exit::Closed)))
}

/// The exit status of a command's error: 141 for a closed standard output ([`closed`]), 1 or
/// 3 for an [`Exit`] anywhere in its chain, else 2.
pub fn code(e: &anyhow::Error) -> i32 {
    if closed(e) {
        return CLOSED;
    }
    match e.chain().find_map(|c| c.downcast_ref::<Exit>()) {
        Some(Exit::CheckFailed(_)) => CHECK_FAILED,
        Some(Exit::Validation(_)) => VALIDATION,
        Some(Exit::Closed) => CLOSED,
        None => ERROR,
    }
}

/// A failed check as an error for `?` (status 1).
pub fn check_failed(message: impl Into<String>) -> anyhow::Error {
    Exit::CheckFailed(message.into()).into()
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context as _;

    #[test]
    fn errors_map_to_their_status() {
        assert_eq!(code(&check_failed("3 pairs exceed --max-rmse")), 1);
        let wrapped = Err::<(), _>(check_failed("x"))
            .context("comparing")
            .unwrap_err();
        assert_eq!(code(&wrapped), 1);
        assert_eq!(code(&Exit::Validation("2 warnings".into()).into()), 3);
        assert_eq!(code(&anyhow::anyhow!("no such file")), 2);
    }
}
