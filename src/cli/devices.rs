//! `sdfmarch devices`: the Vulkan devices, as a table or JSON.

use anyhow::{Context as _, Result};

use sdfmarch::render::list_devices;

#[derive(clap::Args)]
pub struct DevicesArgs {
    /// Print JSON instead of a table (schema `sdfmarch-devices`, docs/schema).
    #[arg(long)]
    json: bool,
}

/// Runs `sdfmarch devices`. A reader that stops early (`| head`) ends the output quietly
/// (status 141, `cli/exit.rs`).
pub fn run(args: DevicesArgs) -> Result<()> {
    let list = list_devices().context("listing Vulkan devices")?;
    let text = if args.json {
        #[derive(serde::Serialize)]
        struct Devices {
            devices: Vec<sdfmarch::DeviceInfo>,
        }
        sdfmarch::report::common::schema::to_json(
            sdfmarch::report::common::schema::names::DEVICES,
            &Devices { devices: list },
        )? + "\n"
    } else {
        list.iter().map(describe).collect()
    };
    super::print::out_str(&text)
}

/// The table's entry of one device.
fn describe(d: &sdfmarch::DeviceInfo) -> String {
    format!(
        "[{}] {} ({}), vendor {:#06x} device {:#06x}\n    driver {} {} (version {}), Vulkan {}, \
         conformance {}\n    UUID {}\n    f64 {}, subgroup {} ({}-{}), timestamps {} ({} ns/tick), \
         max workgroup {:?} / {} invocations\n",
        d.index,
        d.name,
        d.device_type,
        d.vendor_id,
        d.device_id,
        d.driver_id,
        d.driver(),
        d.driver_version,
        d.api_version,
        d.conformance_version,
        d.device_uuid,
        if d.shader_float64 { "yes" } else { "no" },
        d.subgroup_size,
        d.subgroup_size_min,
        d.subgroup_size_max,
        if d.timestamps { "yes" } else { "no" },
        d.timestamp_period_ns,
        d.max_compute_work_group_size,
        d.max_compute_work_group_invocations
    )
}
