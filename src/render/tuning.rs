//! The tuning cache: the best dispatch configuration (workgroup and tile size) that
//! `sdfmarch profile --save` measured, per device, driver, scene, image size class, precision
//! and kernel variant. `sdfmarch render` uses a matching entry unless `--workgroup`/`--tile`
//! are given.
//!
//! The cache is one JSON file, [`FILE_NAME`], in the user's cache directory ([`cache_dir`]):
//! `$SDFMARCH_CACHE_DIR` when set, else `$XDG_CACHE_HOME/sdfmarch`, else
//! `$HOME/.cache/sdfmarch`.
//!
//! An entry only applies to the exact device ([`TuningKey::device_uuid`]) and driver
//! ([`TuningKey::driver_version`] and [`TuningKey::driver_info`]) it was measured on: an entry
//! for the same device, scene and size made with another driver is *stale*
//! ([`Lookup::Stale`]) and is ignored (and replaced by the next save).
//!
//! ```
//! use sdfmarch::render::tuning::{Lookup, TuningCache, TuningEntry, TuningKey, size_class};
//! use sdfmarch::Precision;
//!
//! let key = TuningKey {
//!     device_uuid: "6d657361-3232-2e33-2e36-000000000000".into(),
//!     driver_version: "0.0.1".into(),
//!     driver_info: "Mesa 22.3.6".into(),
//!     scene_hash: "0123456789abcdef".into(),
//!     size_class: size_class(1024, 768),
//!     precision: Precision::F32,
//!     variant: "specialised".into(),
//! };
//! let mut cache = TuningCache::default();
//! cache.insert(TuningEntry::new(key.clone(), "llvmpipe", [16, 8], [256, 256], [1024, 768]));
//! assert!(matches!(cache.lookup(&key), Lookup::Hit(e) if e.workgroup == [16, 8]));
//! let newer_driver = TuningKey { driver_info: "Mesa 23.0.0".into(), ..key };
//! assert!(matches!(cache.lookup(&newer_driver), Lookup::Stale(_)));
//! ```

use std::ffi::OsString;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::codegen::Variant;
use crate::files::FileError;
use crate::gpu::{DeviceInfo, DispatchConfig, PlanLimits, plan_tiles, validate_workgroup};
use crate::precision::Precision;
use crate::scene::Scene;

/// The environment variable that overrides the cache directory.
pub const CACHE_DIR_ENV: &str = "SDFMARCH_CACHE_DIR";

/// The name of the cache file inside the cache directory.
pub const FILE_NAME: &str = "tuning.json";

/// The version of the file format this build reads and writes.
pub const FORMAT_VERSION: u32 = 1;

/// Largest tuning cache file read.
pub const MAX_FILE_BYTES: u64 = 256 << 20;

/// Most tiles an entry may split an image into (each tile is a dispatch): a tile smaller than
/// this allows is a tampered or foreign entry, not a measured best.
pub const MAX_TUNED_TILES: usize = 65_536;

/// Errors of the tuning cache.
#[derive(Debug, thiserror::Error)]
pub enum TuningError {
    /// None of the variables that locate the cache directory is set.
    #[error(
        "cannot locate the cache directory: set {CACHE_DIR_ENV}, XDG_CACHE_HOME (absolute) or HOME"
    )]
    NoCacheDir,
    /// The cache file exists but cannot be read.
    #[error("cannot read the tuning cache {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The cache file is not a tuning cache.
    #[error("the tuning cache {} is not valid ({message}); delete it to start afresh", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        message: String,
    },
    /// The cache file was written by another format version.
    #[error(
        "the tuning cache {} has format version {found}, this sdfmarch uses version {FORMAT_VERSION}; \
         delete it to start afresh", path.display()
    )]
    Version {
        /// The file.
        path: PathBuf,
        /// The version in the file.
        found: u32,
    },
    /// The cache file or its directory cannot be written.
    #[error("cannot write the tuning cache {}: {message}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

/// Result of the tuning cache.
pub type Result<T, E = TuningError> = std::result::Result<T, E>;

/// The cache directory from the values of `SDFMARCH_CACHE_DIR`, `XDG_CACHE_HOME` and `HOME`
/// (empty values count as unset; a relative `XDG_CACHE_HOME` is ignored, as the XDG base
/// directory specification asks).
pub fn cache_dir_from(
    sdfmarch_cache_dir: Option<OsString>,
    xdg_cache_home: Option<OsString>,
    home: Option<OsString>,
) -> Result<PathBuf> {
    let set = |v: Option<OsString>| v.filter(|v| !v.is_empty()).map(PathBuf::from);
    if let Some(dir) = set(sdfmarch_cache_dir) {
        return Ok(dir);
    }
    if let Some(xdg) = set(xdg_cache_home).filter(|p| p.is_absolute()) {
        return Ok(xdg.join("sdfmarch"));
    }
    set(home)
        .map(|h| h.join(".cache").join("sdfmarch"))
        .ok_or(TuningError::NoCacheDir)
}

/// The user's cache directory for sdfmarch, from the environment (see [`cache_dir_from`]).
pub fn cache_dir() -> Result<PathBuf> {
    cache_dir_from(
        std::env::var_os(CACHE_DIR_ENV),
        std::env::var_os("XDG_CACHE_HOME"),
        std::env::var_os("HOME"),
    )
}

/// The cache file in the user's cache directory.
pub fn default_path() -> Result<PathBuf> {
    Ok(cache_dir()?.join(FILE_NAME))
}

/// The size class of a `width`×`height` image: `k` with `2^k` the power of two nearest to the
/// pixel count on a log scale, `k = round(log2(width·height))`. Class `k` holds the pixel
/// counts from `2^(k−½)` up to (not including) `2^(k+½)` ([`size_class_range`]): 1024×768
/// (786 432 pixels) is class 20, like 1024×1024; 640×480 is class 18.
pub fn size_class(width: u32, height: u32) -> u32 {
    let n = u64::from(width) * u64::from(height);
    if n <= 1 {
        return 0;
    }
    // Exact integer test of n ≥ 2^(k+½) ⇔ n² ≥ 2^(2k+1), with k = floor(log2 n).
    let k = 63 - n.leading_zeros();
    let n2 = u128::from(n) * u128::from(n);
    if n2 >= 1u128 << (2 * k + 1) { k + 1 } else { k }
}

/// The pixel counts of size class `k`: `ceil(2^(k−½))..ceil(2^(k+½))` (half-open).
pub fn size_class_range(k: u32) -> std::ops::Range<u64> {
    // The smallest n with n² ≥ 2^(2k−1) (or 0 for class 0) up to the smallest with n² ≥ 2^(2k+1).
    let first = |e: i64| -> u64 {
        if e < 0 {
            return 0;
        }
        let target = 1u128 << e;
        let mut n = (2f64.powf(e as f64 / 2.0)).floor() as u128;
        while n * n < target {
            n += 1;
        }
        while n > 0 && (n - 1) * (n - 1) >= target {
            n -= 1;
        }
        n as u64
    };
    let lo = if k == 0 {
        0
    } else {
        first(2 * i64::from(k) - 1)
    };
    lo..first(2 * i64::from(k) + 1)
}

/// What a tuning entry applies to.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct TuningKey {
    /// `deviceUUID` of the device ([`DeviceInfo::device_uuid`]).
    pub device_uuid: String,
    /// The decoded `driverVersion` ([`DeviceInfo::driver_version`]).
    pub driver_version: String,
    /// The driver information string ([`DeviceInfo::driver_info`]), e.g.
    /// `Mesa 22.3.6 (LLVM 15.0.6)`: some drivers (lavapipe) keep `driverVersion` constant
    /// across releases, so both must match.
    pub driver_info: String,
    /// [`Scene::content_hash`] as 16 hex digits.
    pub scene_hash: String,
    /// The image's [`size_class`].
    pub size_class: u32,
    /// Kernel precision.
    pub precision: Precision,
    /// Kernel variant ([`Variant::name`]).
    pub variant: String,
}

impl TuningKey {
    /// The key of a render of `scene` at `width`×`height` on a device.
    pub fn new(
        info: &DeviceInfo,
        scene: &Scene,
        width: u32,
        height: u32,
        precision: Precision,
        variant: Variant,
    ) -> TuningKey {
        TuningKey {
            device_uuid: info.device_uuid.clone(),
            driver_version: info.driver_version.clone(),
            driver_info: info.driver_info.clone(),
            scene_hash: format!("{:016x}", scene.content_hash()),
            size_class: size_class(width, height),
            precision,
            variant: variant.name().to_string(),
        }
    }

    /// Same device, scene, size class, precision and variant (the driver may differ).
    pub fn same_slot(&self, other: &TuningKey) -> bool {
        self.device_uuid == other.device_uuid
            && self.scene_hash == other.scene_hash
            && self.size_class == other.size_class
            && self.precision == other.precision
            && self.variant == other.variant
    }

    /// The driver as one string: `driver_info (driver_version)`.
    pub fn driver(&self) -> String {
        format!("{} (version {})", self.driver_info, self.driver_version)
    }
}

/// One saved best configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuningEntry {
    /// What it applies to.
    pub key: TuningKey,
    /// The device name (for people reading the file).
    pub device_name: String,
    /// The best workgroup size.
    pub workgroup: [u32; 2],
    /// The best tile size (a tile larger than a later image is clamped to it, as always).
    pub tile: [u32; 2],
    /// The image size that was profiled.
    pub profiled_size: [u32; 2],
    /// Speed-up of this configuration over the default one in that profile (1 when unknown).
    pub speedup: f64,
    /// The metric the profile ranked by (`gpu` or `wall`).
    pub ranked_by: String,
    /// When it was saved, seconds since the Unix epoch.
    pub saved_unix_s: u64,
}

impl TuningEntry {
    /// An entry saved now, with an unknown speed-up.
    pub fn new(
        key: TuningKey,
        device_name: &str,
        workgroup: [u32; 2],
        tile: [u32; 2],
        profiled_size: [u32; 2],
    ) -> TuningEntry {
        TuningEntry {
            key,
            device_name: device_name.to_string(),
            workgroup,
            tile,
            profiled_size,
            speedup: 1.0,
            ranked_by: "gpu".into(),
            saved_unix_s: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_secs())
                .unwrap_or(0),
        }
    }
}

impl TuningEntry {
    /// Checks that this entry can be used for a `width`×`height` render on a device: its
    /// workgroup within the device's limits ([`validate_workgroup`]), its tile at least one
    /// workgroup's invocations, splitting the image into at most [`MAX_TUNED_TILES`] tiles that
    /// fit the device's storage buffers, its profiled size in its size class. The error says
    /// what is wrong; such an entry is ignored, never used.
    pub fn check(&self, info: &DeviceInfo, width: u32, height: u32) -> Result<(), String> {
        let [tw, th] = self.tile;
        let [wx, wy] = self.workgroup;
        validate_workgroup(info, self.workgroup).map_err(|e| e.to_string())?;
        if tw == 0 || th == 0 {
            return Err(format!("tile {tw}x{th} is empty"));
        }
        let (cw, ch) = (tw.min(width), th.min(height));
        if u64::from(cw) * u64::from(ch) < u64::from(wx) * u64::from(wy)
            && (cw, ch) != (width, height)
        {
            return Err(format!(
                "tile {tw}x{th} holds fewer pixels than one {wx}x{wy} workgroup: most of every \
                 dispatch would idle"
            ));
        }
        let config = DispatchConfig {
            tile: self.tile,
            ..DispatchConfig::default()
        };
        let plan = plan_tiles(
            width,
            height,
            self.workgroup,
            &config,
            &PlanLimits::of(info),
        )
        .map_err(|e| e.to_string())?;
        if plan.tiles > MAX_TUNED_TILES {
            return Err(format!(
                "tile {tw}x{th} splits a {width}x{height} image into {} tiles, more than the \
                 {MAX_TUNED_TILES} a measured configuration uses",
                plan.tiles
            ));
        }
        let [pw, ph] = self.profiled_size;
        if size_class(pw, ph) != self.key.size_class {
            return Err(format!(
                "its profiled size {pw}x{ph} is not in its size class 2^{}",
                self.key.size_class
            ));
        }
        Ok(())
    }
}

/// What a lookup found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Lookup<'a> {
    /// An entry for exactly this key.
    Hit(&'a TuningEntry),
    /// An entry for the same device, scene, size class, precision and variant, measured with
    /// another driver: it does not apply.
    Stale(&'a TuningEntry),
    /// Nothing for this device, scene and size.
    Miss,
}

/// The tuning cache file's contents.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TuningCache {
    /// [`FORMAT_VERSION`].
    pub version: u32,
    /// The entries, at most one per slot ([`TuningKey::same_slot`]).
    pub entries: Vec<TuningEntry>,
    /// The error-budget studies of `sdfmarch render --max-error`, at most one per key and
    /// sample count ([`StudyEntry`]).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub studies: Vec<StudyEntry>,
}

impl Default for TuningCache {
    fn default() -> Self {
        TuningCache {
            version: FORMAT_VERSION,
            entries: Vec::new(),
            studies: Vec::new(),
        }
    }
}

impl TuningCache {
    /// Reads a cache file (a regular file of at most [`MAX_FILE_BYTES`]: a FIFO is refused,
    /// never waited on); a missing file is an empty cache.
    pub fn load(path: &Path) -> Result<TuningCache> {
        let text = match crate::files::read_text_limited(path, MAX_FILE_BYTES) {
            Ok(t) => t,
            Err(FileError::Io { cause, .. }) if cause.kind() == std::io::ErrorKind::NotFound => {
                return Ok(TuningCache::default());
            }
            Err(e) => {
                return Err(TuningError::Read {
                    path: path.to_path_buf(),
                    source: std::io::Error::other(e.to_string()),
                });
            }
        };
        let parse_err = |e: serde_json::Error| TuningError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        };
        let value: serde_json::Value = serde_json::from_str(&text).map_err(parse_err)?;
        let found = value.get("version").and_then(|v| v.as_u64());
        match found {
            Some(v) if v == u64::from(FORMAT_VERSION) => {}
            Some(v) => {
                return Err(TuningError::Version {
                    path: path.to_path_buf(),
                    found: u32::try_from(v).unwrap_or(u32::MAX),
                });
            }
            None => {
                return Err(TuningError::Parse {
                    path: path.to_path_buf(),
                    message: "no format version".into(),
                });
            }
        }
        serde_json::from_value(value).map_err(parse_err)
    }

    /// Writes the cache to `path` atomically, creating its directory.
    pub fn save(&self, path: &Path) -> Result<()> {
        let write_err = |message: String| TuningError::Write {
            path: path.to_path_buf(),
            message,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)
                .map_err(|e| write_err(format!("cannot create {}: {e}", dir.display())))?;
        }
        let text = serde_json::to_string_pretty(self).map_err(|e| write_err(e.to_string()))?;
        crate::frame::output::write_file_atomic(path, text.as_bytes())
            .map_err(|e| write_err(e.to_string()))
    }

    /// Reads the cache at `path`, lets `f` change it and writes it back, all under the cache's
    /// file lock (`PATH.lock`, [`crate::files::FileLock`]), so concurrent savers (two
    /// `profile --save`) each add their entry and none is lost. Returns what `f` returns.
    pub fn update<T>(path: &Path, f: impl FnOnce(&mut TuningCache) -> T) -> Result<T> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| TuningError::Write {
                path: path.to_path_buf(),
                message: format!("cannot create {}: {e}", dir.display()),
            })?;
        }
        let _lock = crate::files::FileLock::exclusive(path).map_err(|e| TuningError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        let mut cache = TuningCache::load(path)?;
        let out = f(&mut cache);
        cache.save(path)?;
        Ok(out)
    }

    /// The entry for `key`: an exact match, else a stale one for another driver.
    pub fn lookup(&self, key: &TuningKey) -> Lookup<'_> {
        if let Some(e) = self.entries.iter().find(|e| &e.key == key) {
            return Lookup::Hit(e);
        }
        match self.entries.iter().find(|e| e.key.same_slot(key)) {
            Some(e) => Lookup::Stale(e),
            None => Lookup::Miss,
        }
    }

    /// Adds an entry, replacing the one of the same slot (whatever its driver); returns the
    /// replaced entry.
    pub fn insert(&mut self, entry: TuningEntry) -> Option<TuningEntry> {
        match self
            .entries
            .iter()
            .position(|e| e.key.same_slot(&entry.key))
        {
            Some(i) => Some(std::mem::replace(&mut self.entries[i], entry)),
            None => {
                self.entries.push(entry);
                None
            }
        }
    }
}

/// One error-budget study (`sdfmarch render --max-error`): every configuration of the marcher
/// it measured, with its time and its errors against the oracle on a sample of the pixels, keyed like
/// the dispatch entries ([`TuningKey`]: device, driver, scene, size class of the full image, and
/// the precision and kernel variant of the scene's own settings the speed-up is measured
/// against). The study itself is the report layer's (`report::tradeoff::BudgetStudy`), kept here
/// as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyEntry {
    /// What it applies to (exactly: another driver's study is not used).
    pub key: TuningKey,
    /// The pixels of the image the oracle computed for it.
    pub samples: u64,
    /// The study.
    pub study: serde_json::Value,
    /// When it was saved, seconds since the Unix epoch.
    pub saved_unix_s: u64,
}

impl TuningCache {
    /// The study for exactly this key and sample count.
    pub fn lookup_study(&self, key: &TuningKey, samples: u64) -> Option<&StudyEntry> {
        self.studies
            .iter()
            .find(|e| &e.key == key && e.samples == samples)
    }

    /// Adds a study, replacing the one of the same slot ([`TuningKey::same_slot`]) and sample
    /// count, whatever its driver.
    pub fn insert_study(&mut self, entry: StudyEntry) {
        self.studies
            .retain(|e| !(e.key.same_slot(&entry.key) && e.samples == entry.samples));
        self.studies.push(entry);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn size_classes_are_the_nearest_power_of_two() {
        assert_eq!(size_class(1, 1), 0);
        assert_eq!(size_class(1024, 768), 20);
        assert_eq!(size_class(1024, 1024), 20);
        assert_eq!(size_class(640, 480), 18);
        assert_eq!(size_class(41, 29), 10);
        // Every pixel count falls in the range of its class, and the ranges tile the line.
        for k in 0..40 {
            let r = size_class_range(k);
            assert_eq!(r.end, size_class_range(k + 1).start, "class {k}");
            for n in [r.start, r.end - 1] {
                let (w, h) = if n <= u64::from(u32::MAX) {
                    (n as u32, 1)
                } else {
                    continue;
                };
                if n > 0 {
                    assert_eq!(size_class(w, h), k, "{n} pixels");
                }
            }
        }
        // Class 19 runs from 2^18.5 ≈ 370 727.6 to 2^19.5 ≈ 741 455.2 pixels.
        assert_eq!(size_class_range(19), 370_728..741_456);
        assert_eq!(size_class(741_455, 1), 19);
        assert_eq!(size_class(741_456, 1), 20);
    }

    #[test]
    fn cache_dir_prefers_the_override_then_xdg_then_home() {
        let s = |v: &str| Some(OsString::from(v));
        assert_eq!(
            cache_dir_from(s("/tmp/c"), s("/x"), s("/h")).unwrap(),
            PathBuf::from("/tmp/c")
        );
        assert_eq!(
            cache_dir_from(None, s("/x"), s("/h")).unwrap(),
            PathBuf::from("/x/sdfmarch")
        );
        assert_eq!(
            cache_dir_from(s(""), s("relative"), s("/h")).unwrap(),
            PathBuf::from("/h/.cache/sdfmarch")
        );
        assert!(matches!(
            cache_dir_from(None, None, s("")),
            Err(TuningError::NoCacheDir)
        ));
    }
}
