//! Cleanup on SIGINT, SIGTERM and SIGHUP: the temporary files and scratch folders the process
//! has open are removed ([`sdfmarch::files::remove_pending`]), then the process ends by the
//! signal, as it would have without the handler (a shell sees status 128 + the signal's
//! number). An output being replaced keeps its old contents: the rename either happened or
//! did not.

use super::print::say;
use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};

/// Starts the thread that waits for the signals.
pub fn install() {
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return;
    };
    let started = std::thread::Builder::new()
        .name("sdfmarch-signals".into())
        .spawn(move || {
            if let Some(signal) = signals.forever().next() {
                sdfmarch::files::remove_pending();
                let _ = signal_hook::low_level::emulate_default_handler(signal);
                std::process::exit(128 + signal);
            }
        });
    if let Err(e) = started {
        say!("warning: no cleanup on interruption ({e})");
    }
}
