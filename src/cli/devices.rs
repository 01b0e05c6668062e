//! `sdfmarch devices`: the Vulkan devices, as a table or JSON.

use anyhow::{Context as _, Result};

use sdfmarch::render::list_devices;

#[derive(clap::Args)]
pub struct DevicesArgs {
    /// Print JSON instead of a table (schema `sdfmarch-devices`, docs/schema).
    #[arg(long)]
    json: bool,
}

/// Runs `sdfmarch devices`.
pub fn run(args: DevicesArgs) -> Result<()> {
    let list = list_devices().context("listing Vulkan devices")?;
    if args.json {
        #[derive(serde::Serialize)]
        struct Devices {
            devices: Vec<sdfmarch::DeviceInfo>,
        }
        let json = sdfmarch::report::common::schema::to_json(
            sdfmarch::report::common::schema::names::DEVICES,
            &Devices { devices: list },
        )?;
        println!("{json}");
        return Ok(());
    }
    for d in &list {
        println!(
            "[{}] {} ({})\n    driver {} {} (version {}), Vulkan {}\n    UUID {}\n    f64 {}, subgroup {}, timestamps {} ({} ns/tick), max workgroup {:?} / {} invocations",
            d.index,
            d.name,
            d.device_type,
            d.driver_name,
            d.driver_info,
            d.driver_version,
            d.api_version,
            d.device_uuid,
            if d.shader_float64 { "yes" } else { "no" },
            d.subgroup_size,
            if d.timestamps { "yes" } else { "no" },
            d.timestamp_period_ns,
            d.max_compute_work_group_size,
            d.max_compute_work_group_invocations
        );
    }
    Ok(())
}
