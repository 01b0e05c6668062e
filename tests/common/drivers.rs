//! The Vulkan drivers installed beside the system's by `scripts/install-drivers.sh`: their folder
//! (`$SDFMARCH_DRIVERS_DIR`, else `.drivers/` in the repository), read from its `drivers.txt`
//! (`<name> <manifest> <package>=<version>` per line).
//!
//! In CI (`CI` or `SDFMARCH_REQUIRE_DRIVERS=1` set; `.ci/run` sets the latter) a missing folder
//! or a missing SwiftShader fails the tests; elsewhere the folder may be absent and the tests
//! say to run the script. A driver that is listed but whose manifest or library is gone fails
//! everywhere.

use std::path::{Path, PathBuf};

/// The drivers CI must have.
pub const REQUIRED: &[&str] = &["swiftshader"];

/// An installed driver.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Driver {
    /// Its name in `drivers.txt` (`swiftshader`, `mesa-backports`).
    pub name: String,
    /// Its ICD manifest (absolute path).
    pub manifest: PathBuf,
    /// `package=version` it was unpacked from.
    pub package: String,
}

impl Driver {
    /// A word the device's name or driver information must contain, so a test can tell that
    /// the loader opened this driver and not the system's: `SwiftShader` for chromium-common,
    /// the upstream version (`25.0.7`) for a Mesa package.
    pub fn expected_token(&self) -> Option<String> {
        let (package, version) = self.package.split_once('=')?;
        match package {
            "chromium-common" => Some("SwiftShader".into()),
            p if p.starts_with("mesa") => Some(version.split(['-', '~', '+']).next()?.to_string()),
            _ => None,
        }
    }
}

/// The drivers folder.
pub fn drivers_dir() -> PathBuf {
    std::env::var_os("SDFMARCH_DRIVERS_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join(".drivers"))
}

/// Whether the extra drivers are required (CI).
pub fn required() -> bool {
    let set = |k: &str| std::env::var(k).is_ok_and(|v| !v.is_empty() && v != "0");
    set("CI") || set("SDFMARCH_REQUIRE_DRIVERS")
}

/// The library a manifest names (`ICD.library_path`).
fn library_of(manifest: &Path) -> Result<PathBuf, String> {
    let text = std::fs::read_to_string(manifest)
        .map_err(|e| format!("cannot read {}: {e}", manifest.display()))?;
    let json: serde_json::Value = serde_json::from_str(&text)
        .map_err(|e| format!("{} is not JSON: {e}", manifest.display()))?;
    let lib = json["ICD"]["library_path"]
        .as_str()
        .ok_or_else(|| format!("{} has no ICD.library_path", manifest.display()))?;
    let lib = PathBuf::from(lib);
    if !lib.is_absolute() {
        return Err(format!(
            "{} names its library without a path ({}): the loader would load the system's \
             driver instead; run scripts/install-drivers.sh",
            manifest.display(),
            lib.display()
        ));
    }
    Ok(lib)
}

/// Parses `drivers.txt` of `dir` and checks every manifest and library.
pub fn read_drivers(dir: &Path) -> Result<Vec<Driver>, String> {
    let list = dir.join("drivers.txt");
    let text = std::fs::read_to_string(&list).map_err(|e| {
        format!(
            "no drivers list {} ({e}): run scripts/install-drivers.sh",
            list.display()
        )
    })?;
    let mut out = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let parts: Vec<&str> = line.split_whitespace().collect();
        let [name, manifest, package] = parts[..] else {
            return Err(format!(
                "{}:{}: expected `<name> <manifest> <package>=<version>`, got '{line}'",
                list.display(),
                n + 1
            ));
        };
        let manifest = PathBuf::from(manifest);
        let lib = library_of(&manifest)?;
        if !lib.is_file() {
            return Err(format!(
                "{}: the library {} of driver '{name}' is missing: run scripts/install-drivers.sh",
                manifest.display(),
                lib.display()
            ));
        }
        out.push(Driver {
            name: name.to_string(),
            manifest,
            package: package.to_string(),
        });
    }
    Ok(out)
}

/// The installed drivers, or why there are none: `Err` when the tests must fail (a broken
/// installation, or CI without the required drivers); `Ok(empty)` with a printed note when the
/// folder is simply absent outside CI.
pub fn installed_drivers() -> Result<Vec<Driver>, String> {
    let dir = drivers_dir();
    if !dir.join("drivers.txt").is_file() && !required() {
        eprintln!(
            "note: no extra Vulkan drivers in {} (run scripts/install-drivers.sh to test \
             SwiftShader and a second Mesa); only the system driver is tested",
            dir.display()
        );
        return Ok(Vec::new());
    }
    let drivers = read_drivers(&dir)?;
    if required() {
        for r in REQUIRED {
            if !drivers.iter().any(|d| d.name == *r) {
                return Err(format!(
                    "driver '{r}' is required in CI but {}/drivers.txt does not list it: run \
                     scripts/install-drivers.sh",
                    dir.display()
                ));
            }
        }
    }
    Ok(drivers)
}
