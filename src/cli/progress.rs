//! Progress on the terminal for work that takes more than a moment: the render's tile bar and
//! spinners for the long steps before it (reading a large scene, preparing its kernel). Each
//! stays hidden until it has taken [`delay`] (400 ms; `SDFMARCH_PROGRESS_AFTER_MS` sets it, for
//! tests), and indicatif draws only on a terminal, so pipes and `--quiet` see nothing.

use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How long work runs before its progress is shown: 400 ms, or `SDFMARCH_PROGRESS_AFTER_MS`.
pub fn delay() -> Duration {
    let ms = std::env::var("SDFMARCH_PROGRESS_AFTER_MS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(400);
    Duration::from_millis(ms)
}

/// A progress bar that stays hidden for renders that finish within a moment.
pub(crate) struct Progress {
    pub(crate) bar: ProgressBar,
    start: Instant,
    delay: Duration,
    shown: std::sync::atomic::AtomicBool,
}

impl Progress {
    /// A bar of `total` items named `unit`.
    pub(crate) fn new(total: u64, unit: &str) -> Progress {
        let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(&format!(
                "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} (eta {{eta}})"
            ))
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        Progress {
            bar,
            start: Instant::now(),
            delay: delay(),
            shown: false.into(),
        }
    }

    /// Items done so far (shown once the bar has taken [`delay`]).
    pub(crate) fn set(&self, pos: u64) {
        use std::sync::atomic::Ordering;
        if !self.shown.load(Ordering::Relaxed) && self.start.elapsed() >= self.delay {
            self.shown.store(true, Ordering::Relaxed);
            self.bar.set_draw_target(ProgressDrawTarget::stderr());
        }
        self.bar.set_position(pos.max(self.bar.position()));
    }

    /// Clears the bar.
    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }

    /// A spinner saying `what` is being done, shown once it has taken [`delay`] (a million
    /// primitives take seconds to read and to prepare); end it with `finish_and_clear`.
    pub(crate) fn spinner(what: String) -> ProgressBar {
        let spinner = ProgressBar::with_draw_target(None, ProgressDrawTarget::hidden());
        spinner.set_style(
            ProgressStyle::with_template("{elapsed_precise} {spinner} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        spinner.set_message(what);
        let later = spinner.clone();
        let wait = delay();
        std::thread::spawn(move || {
            std::thread::sleep(wait);
            if !later.is_finished() {
                later.set_draw_target(ProgressDrawTarget::stderr());
                later.enable_steady_tick(Duration::from_millis(120));
            }
        });
        spinner
    }
}
