//! What every JSON report carries: the schema it follows (a name and a version,
//! `docs/schema/NAME.schema.json`), the version of the tool that wrote it, and the device it ran
//! on in one shape ([`Device`]). A report's JSON is written through [`to_json`], which puts the
//! header first.
//!
//! The names are stable: a field is renamed or changes meaning only with a new schema version
//! (`docs/schema/README.md`).

use serde::{Deserialize, Serialize};

use crate::render::DeviceInfo;

/// The version of sdfmarch that wrote a report.
pub const TOOL_VERSION: &str = env!("CARGO_PKG_VERSION");

/// The schema a report follows: `docs/schema/<name>.schema.json`, at `version`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SchemaId {
    /// The report's schema name, e.g. `sdfmarch-render`.
    pub name: String,
    /// Its version; raised when a field is removed, renamed or changes meaning.
    pub version: u32,
}

/// Scene to pipeline ready on one Vulkan device, in its parts: `render --json`'s `ready`
/// (written by the command line, read back by the bench's compile measurement). `kernel_s`,
/// `pipeline_s` and `warmup_s` add up to the report's `compile_s`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Ready {
    /// The kernel: its key, and the SPIR-V read from the kernel cache (checked and validated)
    /// or generated and compiled; on a thread of its own while the device opens.
    pub kernel_s: f64,
    /// Of which the compiler's start-up (glslang's built-in tables), when this process
    /// compiled a kernel; 0 when it read one.
    pub compiler_startup_s: f64,
    /// Pipeline creation.
    pub pipeline_s: f64,
    /// The warm-up dispatch of one workgroup (the driver's deferred compile).
    pub warmup_s: f64,
    /// What of this the render waited for once the device was open: the rest of the kernel's
    /// thread (`kernel_s` runs while the device opens), pipeline creation and the warm-up —
    /// the wait `compile_s` adds to the render.
    pub after_device_s: f64,
}

/// The schemas, one per command with JSON output, and their versions.
pub mod names {
    /// `render --json`.
    pub const RENDER: (&str, u32) = ("sdfmarch-render", 1);
    /// `compare`'s `PREFIX.json`.
    pub const COMPARE: (&str, u32) = ("sdfmarch-compare", 2);
    /// `bench --json`.
    pub const BENCH: (&str, u32) = ("sdfmarch-bench", 1);
    /// `profile`'s `PREFIX.json`.
    pub const PROFILE: (&str, u32) = ("sdfmarch-profile", 1);
    /// `stability --json`.
    pub const STABILITY: (&str, u32) = ("sdfmarch-stability", 1);
    /// `tradeoff`'s `PREFIX.json`.
    pub const TRADEOFF: (&str, u32) = ("sdfmarch-tradeoff", 1);
    /// `probe --json`.
    pub const PROBE: (&str, u32) = ("sdfmarch-probe", 1);
    /// `devices --json`.
    pub const DEVICES: (&str, u32) = ("sdfmarch-devices", 1);
}

/// The device a report ran on, in the one shape every report uses: the fields of
/// [`DeviceInfo`] that identify a device and its driver, with the same names and types (ids in
/// hex), so `devices --json` lists a superset of it per device.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize, Default)]
pub struct Device {
    /// Device name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits)`.
    pub name: String,
    /// `discrete-gpu`, `integrated-gpu`, `virtual-gpu`, `cpu` or `other`.
    pub device_type: String,
    /// Vendor id, hex (`0x10005`).
    pub vendor_id: String,
    /// Device id, hex.
    pub device_id: String,
    /// `VkDriverId` without its prefix (`MESA_LLVMPIPE`); empty when unknown.
    pub driver_id: String,
    /// Driver name (`llvmpipe`); empty when unknown.
    pub driver_name: String,
    /// Driver information (`Mesa 22.3.6 (LLVM 15.0.6)`); empty when unknown.
    pub driver_info: String,
    /// `driverVersion` decoded with the vendor's scheme.
    pub driver_version: String,
    /// The device's Vulkan API version.
    pub api_version: String,
    /// The conformance suite version the driver passed; empty when unknown.
    pub conformance_version: String,
    /// `deviceUUID`, 8-4-4-4-12 hex digits.
    pub device_uuid: String,
    /// The default subgroup size (0 when unknown).
    pub subgroup_size: u32,
    /// The smallest subgroup size.
    pub subgroup_size_min: u32,
    /// The largest subgroup size.
    pub subgroup_size_max: u32,
}

impl From<&DeviceInfo> for Device {
    fn from(d: &DeviceInfo) -> Device {
        Device {
            name: d.name.clone(),
            device_type: d.device_type.clone(),
            vendor_id: format!("{:#06x}", d.vendor_id),
            device_id: format!("{:#06x}", d.device_id),
            driver_id: d.driver_id.clone(),
            driver_name: d.driver_name.clone(),
            driver_info: d.driver_info.clone(),
            driver_version: d.driver_version.clone(),
            api_version: d.api_version.clone(),
            conformance_version: d.conformance_version.clone(),
            device_uuid: d.device_uuid.clone(),
            subgroup_size: d.subgroup_size,
            subgroup_size_min: d.subgroup_size_min,
            subgroup_size_max: d.subgroup_size_max,
        }
    }
}

impl Device {
    /// The CPU reference as a device: `name` (the CPU model), type `host`, the driver
    /// `sdfmarch CPU reference` at the crate's version, the target (`x86_64-linux`) as driver
    /// information; no ids.
    pub fn cpu_reference(name: String) -> Device {
        Device {
            name,
            device_type: "host".into(),
            driver_name: "sdfmarch CPU reference".into(),
            driver_info: format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS),
            driver_version: TOOL_VERSION.into(),
            ..Device::default()
        }
    }
}

/// A report with its header in front: `schema`, `tool_version`, then the report's fields.
#[derive(Serialize)]
struct Document<'a, T: Serialize> {
    schema: SchemaId,
    tool_version: &'static str,
    #[serde(flatten)]
    body: &'a T,
}

/// The pretty-printed JSON of a report (a struct, which must not have fields named `schema` or
/// `tool_version`) with its header, under the schema `(name, version)` of [`names`].
pub fn to_json<T: Serialize>(schema: (&str, u32), report: &T) -> serde_json::Result<String> {
    serde_json::to_string_pretty(&document(schema, report))
}

fn document<'a, T: Serialize>((name, version): (&str, u32), report: &'a T) -> Document<'a, T> {
    Document {
        schema: SchemaId {
            name: name.to_string(),
            version,
        },
        tool_version: TOOL_VERSION,
        body: report,
    }
}

/// [`to_json`] as a [`serde_json::Value`].
pub fn to_value<T: Serialize>(
    schema: (&str, u32),
    report: &T,
) -> serde_json::Result<serde_json::Value> {
    serde_json::to_value(document(schema, report))
}

/// Serialises a [`DeviceInfo`] kept by a report as its [`Device`].
pub fn device_info<S: serde::Serializer>(
    d: &DeviceInfo,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    Device::from(d).serialize(s)
}

/// [`device_info`] of an optional device (`null` when none ran).
pub fn opt_device_info<S: serde::Serializer>(
    d: &Option<DeviceInfo>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    d.as_ref().map(Device::from).serialize(s)
}

/// Seconds from nanoseconds, for serialising a field kept in nanoseconds as seconds.
pub fn ns_as_s<S: serde::Serializer>(v: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_f64(v * 1e-9)
}

/// Seconds from milliseconds, for serialising a field kept in milliseconds as seconds.
pub fn ms_as_s<S: serde::Serializer>(v: &f64, s: S) -> std::result::Result<S::Ok, S::Error> {
    s.serialize_f64(v * 1e-3)
}

/// [`ns_as_s`] of each value.
pub fn ns_vec_as_s<S: serde::Serializer>(v: &[f64], s: S) -> std::result::Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| x * 1e-9))
}

/// [`ms_as_s`] of each value.
pub fn ms_vec_as_s<S: serde::Serializer>(v: &[f64], s: S) -> std::result::Result<S::Ok, S::Error> {
    s.collect_seq(v.iter().map(|x| x * 1e-3))
}

/// [`ns_as_s`] of an optional value.
pub fn opt_ns_as_s<S: serde::Serializer>(
    v: &Option<f64>,
    s: S,
) -> std::result::Result<S::Ok, S::Error> {
    match v {
        Some(x) => s.serialize_some(&(x * 1e-9)),
        None => s.serialize_none(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Serialize)]
    struct R {
        a: u32,
    }

    #[test]
    fn the_header_comes_first() {
        let j = to_json(names::RENDER, &R { a: 1 }).unwrap();
        let v: serde_json::Value = serde_json::from_str(&j).unwrap();
        assert_eq!(v["schema"]["name"], "sdfmarch-render");
        assert_eq!(v["schema"]["version"], 1);
        assert_eq!(v["tool_version"], TOOL_VERSION);
        assert_eq!(v["a"], 1);
        let first = j.find("\"schema\"").unwrap();
        assert!(first < j.find("\"a\"").unwrap(), "{j}");
    }
}
