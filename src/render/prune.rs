//! The kernel cache's bound. Every scene rendered, and every build of sdfmarch (the key holds
//! its source fingerprint), leaves an entry in a cache folder's [`super::SPIRV_CACHE_DIR`]: up
//! to megabytes each for large scenes, their culling structures included. Left alone, the folder
//! only grows. So the entries hold at most a number of bytes together
//! ([`DEFAULT_KERNEL_CACHE_BYTES`], or [`KERNEL_CACHE_MAX_ENV`] MiB). After each entry a renderer
//! writes, the least recently used ones beyond that bound are removed ([`prune_kernels`]).
//! Reading an entry marks it used ([`mark_used`]: its modification time set to now), so the
//! scenes rendered often stay. The entry just written always stays. Temporaries of writers that
//! died (older than [`STALE_TEMPORARY`]) are removed too; younger ones may be another process's
//! write in progress. Removing an entry another process is about to read costs that process a
//! compile, never a wrong kernel: a file it has open stays readable, and a missing one is a miss.

use std::ffi::OsStr;
use std::path::{Path, PathBuf};
use std::time::{Duration, SystemTime};

use super::{RenderError, Result};

/// The variable that bounds the kernel cache, in MiB ([`kernel_cache_limit`]).
pub const KERNEL_CACHE_MAX_ENV: &str = "SDFMARCH_CACHE_MAX_MIB";

/// The bound of the kernel cache's entries when [`KERNEL_CACHE_MAX_ENV`] is not set: 1 GiB,
/// Mesa's default for its shader cache.
pub const DEFAULT_KERNEL_CACHE_BYTES: u64 = 1 << 30;

/// Age past which a writer's temporary in the kernel folder is taken as left by a writer that
/// died.
pub const STALE_TEMPORARY: Duration = Duration::from_secs(3600);

/// The kernel cache's bound in bytes from [`KERNEL_CACHE_MAX_ENV`] (a whole number of MiB;
/// unset or empty: [`DEFAULT_KERNEL_CACHE_BYTES`]).
pub fn kernel_cache_limit() -> Result<u64> {
    kernel_cache_limit_from(std::env::var_os(KERNEL_CACHE_MAX_ENV).as_deref())
}

/// [`kernel_cache_limit`] of a given value of the variable.
pub(super) fn kernel_cache_limit_from(value: Option<&OsStr>) -> Result<u64> {
    let Some(v) = value.filter(|v| !v.is_empty()) else {
        return Ok(DEFAULT_KERNEL_CACHE_BYTES);
    };
    let text = v.to_string_lossy();
    text.trim()
        .parse::<u64>()
        .ok()
        .and_then(|mib| mib.checked_mul(1 << 20))
        .ok_or_else(|| RenderError::CacheLimit {
            variable: KERNEL_CACHE_MAX_ENV,
            value: text.into_owned(),
        })
}

/// What [`prune_kernels`] removed.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Pruned {
    /// Entries removed.
    pub entries: usize,
    /// Their bytes.
    pub bytes: u64,
    /// Temporaries of dead writers removed.
    pub temporaries: usize,
}

/// A file of the kernel folder: its path, size and last use.
struct Entry {
    path: PathBuf,
    bytes: u64,
    used: SystemTime,
}

/// Removes the least recently used entries (`*.spv`, oldest modification time first) of the
/// kernel folder `spirv_dir` until the rest hold at most `max_bytes`, never `keep`, and the
/// temporaries (`.*.tmp.spv`) older than [`STALE_TEMPORARY`]. A file that vanished meanwhile
/// (another process pruned it) is passed over.
pub fn prune_kernels(spirv_dir: &Path, keep: &Path, max_bytes: u64) -> std::io::Result<Pruned> {
    let now = SystemTime::now();
    let mut entries = Vec::new();
    let mut pruned = Pruned::default();
    for item in std::fs::read_dir(spirv_dir)? {
        let Ok(item) = item else { continue };
        let name = item.file_name();
        let name = name.to_string_lossy();
        let Ok(meta) = item.metadata() else { continue };
        if !meta.is_file() || !name.ends_with(".spv") {
            continue;
        }
        let used = meta.modified().unwrap_or(now);
        if name.starts_with('.') {
            let stale = now
                .duration_since(used)
                .is_ok_and(|age| age > STALE_TEMPORARY);
            if stale && std::fs::remove_file(item.path()).is_ok() {
                pruned.temporaries += 1;
            }
            continue;
        }
        entries.push(Entry {
            path: item.path(),
            bytes: meta.len(),
            used,
        });
    }
    let mut total: u64 = entries.iter().map(|e| e.bytes).sum();
    entries.sort_by(|a, b| a.used.cmp(&b.used).then_with(|| a.path.cmp(&b.path)));
    for e in entries {
        if total <= max_bytes {
            break;
        }
        if e.path == keep {
            continue;
        }
        match std::fs::remove_file(&e.path) {
            Ok(()) => {
                pruned.entries += 1;
                pruned.bytes += e.bytes;
            }
            Err(err) if err.kind() == std::io::ErrorKind::NotFound => {}
            Err(err) => return Err(err),
        }
        total -= e.bytes;
    }
    Ok(pruned)
}

/// Marks a kernel entry used: its modification time set to now, so [`prune_kernels`] keeps it
/// longer. Best effort: a read-only folder keeps the time it has.
pub(super) fn mark_used(path: &Path) {
    if let Ok(file) = std::fs::File::options().append(true).open(path) {
        let _ = file.set_modified(SystemTime::now());
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of `bytes` bytes in `dir`, last modified `age` ago.
    fn file(dir: &Path, name: &str, bytes: usize, age: Duration) -> PathBuf {
        let path = dir.join(name);
        std::fs::write(&path, vec![7u8; bytes]).unwrap();
        let f = std::fs::File::options().append(true).open(&path).unwrap();
        f.set_modified(SystemTime::now() - age).unwrap();
        path
    }

    #[test]
    fn the_least_recently_used_entries_go_until_the_rest_fit_and_the_new_one_stays() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        let min = |m: u64| Duration::from_secs(60 * m);
        let oldest = file(d, "a.spv", 400, min(50));
        let old = file(d, "b.spv", 300, min(40));
        let used = file(d, "c.spv", 200, min(30));
        let new = file(d, "d.spv", 500, min(0));
        let other = file(d, "notes.txt", 10_000, min(90));
        let young_tmp = file(d, ".e.spv.AbC123.tmp.spv", 900, min(5));
        let stale_tmp = file(d, ".f.spv.XyZ789.tmp.spv", 900, min(120));
        // 1400 bytes of entries, 800 allowed: the two oldest go, c and d stay.
        let p = prune_kernels(d, &new, 800).unwrap();
        assert_eq!(
            p,
            Pruned {
                entries: 2,
                bytes: 700,
                temporaries: 1
            }
        );
        assert!(!oldest.exists() && !old.exists());
        assert!(used.exists() && new.exists());
        assert!(
            other.exists(),
            "only kernel entries are the cache's to remove"
        );
        assert!(
            young_tmp.exists(),
            "a young temporary may be a write in progress"
        );
        assert!(!stale_tmp.exists());
        // Marked used, c outlives d; the entry just written stays even alone over the bound.
        std::fs::File::options()
            .append(true)
            .open(&new)
            .unwrap()
            .set_modified(SystemTime::now() - min(20))
            .unwrap();
        mark_used(&used);
        let newest = file(d, "g.spv", 1000, min(0));
        let p = prune_kernels(d, &newest, 1200).unwrap();
        assert_eq!(p.entries, 1);
        assert!(used.exists() && !new.exists() && newest.exists());
        let p = prune_kernels(d, &newest, 0).unwrap();
        assert_eq!((p.entries, p.bytes), (1, 200));
        assert!(newest.exists() && !used.exists());
        // Within the bound nothing goes.
        assert_eq!(prune_kernels(d, &newest, 1000).unwrap(), Pruned::default());
        assert!(newest.exists());
    }

    #[test]
    fn the_bound_is_read_in_mib_and_a_bad_value_names_the_variable() {
        assert_eq!(
            kernel_cache_limit_from(None).unwrap(),
            DEFAULT_KERNEL_CACHE_BYTES
        );
        assert_eq!(
            kernel_cache_limit_from(Some(OsStr::new(""))).unwrap(),
            DEFAULT_KERNEL_CACHE_BYTES
        );
        assert_eq!(
            kernel_cache_limit_from(Some(OsStr::new("64"))).unwrap(),
            64 << 20
        );
        assert_eq!(kernel_cache_limit_from(Some(OsStr::new("0"))).unwrap(), 0);
        for bad in ["-1", "1.5", "lots", "99999999999999999999"] {
            let e = kernel_cache_limit_from(Some(OsStr::new(bad)))
                .unwrap_err()
                .to_string();
            assert!(e.contains(KERNEL_CACHE_MAX_ENV) && e.contains(bad), "{e}");
        }
    }
}
