//! The host a report ran on: CPU model, cores, operating system and the load average before and
//! after (a loaded machine makes timings noisy; on a CPU Vulkan device such as lavapipe the
//! "GPU" competes for the same cores).

use serde::Serialize;

/// Facts about the host.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Machine {
    /// The CPU model (`/proc/cpuinfo`), when known.
    pub cpu_model: Option<String>,
    /// Logical CPU cores.
    pub logical_cores: usize,
    /// The operating system (`/etc/os-release` PRETTY_NAME, else the target OS).
    pub os: String,
    /// The kernel release (`/proc/sys/kernel/osrelease`), when known.
    pub kernel: Option<String>,
    /// One-minute load average when the report started.
    pub load_before: Option<f64>,
    /// One-minute load average when it ended.
    pub load_after: Option<f64>,
}

impl Machine {
    /// The host now (the load goes into [`Machine::load_before`]).
    pub fn now() -> Machine {
        let read = |p: &str| std::fs::read_to_string(p).ok();
        let os = read("/etc/os-release")
            .and_then(|t| {
                t.lines()
                    .find_map(|l| l.strip_prefix("PRETTY_NAME="))
                    .map(|v| v.trim_matches('"').to_string())
            })
            .unwrap_or_else(|| std::env::consts::OS.to_string());
        Machine {
            cpu_model: cpu_model(),
            logical_cores: std::thread::available_parallelism().map_or(1, |n| n.get()),
            os,
            kernel: read("/proc/sys/kernel/osrelease").map(|s| s.trim().to_string()),
            load_before: load_average(),
            load_after: None,
        }
    }

    /// One line: model, cores, OS, kernel, load.
    pub fn describe(&self) -> String {
        let load = match (self.load_before, self.load_after) {
            (Some(a), Some(b)) => format!(", load {a:.2} → {b:.2}"),
            (Some(a), None) => format!(", load {a:.2}"),
            _ => String::new(),
        };
        format!(
            "{}, {} logical cores, {}{}{load}",
            self.cpu_model.as_deref().unwrap_or("unknown CPU"),
            self.logical_cores,
            self.os,
            self.kernel
                .as_deref()
                .map_or(String::new(), |k| format!(" (Linux {k})"))
        )
    }

    /// A warning when the load average exceeded the cores: other processes competed.
    pub fn load_warning(&self) -> Option<String> {
        let worst = self
            .load_before
            .into_iter()
            .chain(self.load_after)
            .fold(0.0, f64::max);
        (worst > self.logical_cores as f64).then(|| {
            format!(
                "the load average reached {worst:.2} on {} cores: other processes competed for \
                 the CPU, so the times are noisy",
                self.logical_cores
            )
        })
    }
}

/// The CPU model name from `/proc/cpuinfo`, when there is one.
pub fn cpu_model() -> Option<String> {
    let text = std::fs::read_to_string("/proc/cpuinfo").ok()?;
    text.lines()
        .find(|l| l.starts_with("model name"))
        .and_then(|l| l.split_once(':'))
        .map(|(_, v)| v.trim().to_string())
        .filter(|v| !v.is_empty())
}

/// The one-minute load average, where the system reports one.
pub fn load_average() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/loadavg").ok()?;
    text.split_whitespace().next()?.parse().ok()
}
