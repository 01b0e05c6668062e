//! `render --device all` or `--device 0,2`: which devices a render shares its tiles among (checked
//! before any work), opening them (one device too: [`open_renderer`]), and the summary's lines
//! per device.

use super::print::say;
use std::path::Path;

use anyhow::{Context as _, Result, bail};

use sdfmarch::render::{
    DEFAULT_KERNEL_CACHE_BYTES, DeviceInfo, DeviceSelector, DeviceShare, GpuOptions, MultiRendered,
    VulkanRenderer, kernel_cache_limit, list_devices, same_driver,
};

use sdfmarch::frame::codec::FrameMeta;

use super::args::{DeviceChoice, RenderDeviceArg};

/// The devices `--device` names when it names several (`all`, `0,2`): `None` for one device
/// (the single-device render). `all` on a machine with one device renders on it and says so.
/// Refused: an index out of range (naming the flag and the devices), devices of different
/// drivers without `--allow-mixed`.
pub fn choose(arg: &RenderDeviceArg) -> Result<Option<Vec<DeviceInfo>>> {
    let (flag, wanted) = match &arg.device {
        Some(DeviceChoice::All) => ("all".to_string(), None),
        Some(DeviceChoice::List(l)) => (list_words(l), Some(l.clone())),
        _ => {
            if arg.allow_mixed {
                bail!(
                    "--allow-mixed applies to a render on several devices: give --device all or --device 0,2"
                );
            }
            return Ok(None);
        }
    };
    let all = list_devices().context("listing Vulkan devices for --device")?;
    let listing = all.iter().map(short).collect::<Vec<_>>().join("; ");
    let chosen: Vec<DeviceInfo> = match wanted {
        None => all
            .iter()
            .filter(|d| d.queue_family.is_some())
            .cloned()
            .collect(),
        Some(list) => list
            .iter()
            .map(|&i| {
                all.iter().find(|d| d.index == i).cloned().with_context(|| {
                    format!("--device {flag}: there is no device {i}; the devices are: {listing}")
                })
            })
            .collect::<Result<_>>()?,
    };
    if chosen.is_empty() {
        bail!("--device {flag}: no device has a compute queue; the devices are: {listing}");
    }
    if let Some(d) = chosen.iter().find(|d| d.queue_family.is_none()) {
        bail!(
            "--device {flag}: device [{}] {} has no compute queue",
            d.index,
            d.name
        );
    }
    if chosen.len() == 1 {
        let d = &chosen[0];
        say!(
            "note: --device {flag}: one device only, [{}] {}: rendering on it alone",
            d.index,
            d.name
        );
        return Ok(Some(chosen));
    }
    let mixed = chosen.iter().any(|d| !same_driver(d, &chosen[0]));
    if mixed && !arg.allow_mixed {
        bail!(
            "--device {flag}: the devices run different drivers ({}): the image would be a mosaic \
             of the drivers' pixels; give --allow-mixed to render it anyway (the summary then \
             says which tiles each device rendered), or choose devices of one driver",
            chosen.iter().map(short).collect::<Vec<_>>().join(", ")
        );
    }
    Ok(Some(chosen))
}

/// `0,2` of a list.
fn list_words(l: &[usize]) -> String {
    l.iter()
        .map(|i| i.to_string())
        .collect::<Vec<_>>()
        .join(",")
}

/// `[1] llvmpipe (Mesa 25.0.7)`.
fn short(d: &DeviceInfo) -> String {
    format!("[{}] {} ({})", d.index, d.name, d.driver())
}

/// Opens each device (with the kernel cache folder when there is one, its kernels bounded to
/// `limit` bytes), in order.
pub fn open(
    devices: &[DeviceInfo],
    options: &GpuOptions,
    (cache, limit): (Option<&Path>, u64),
) -> Result<Vec<VulkanRenderer>> {
    devices
        .iter()
        .map(|d| {
            let options = GpuOptions {
                device: Some(DeviceSelector::Index(d.index)),
                ..options.clone()
            };
            open_renderer(&options, (cache, limit))
                .with_context(|| format!("opening Vulkan device {}", short(d)))
        })
        .collect()
}

/// Opens the device of `options`, with the kernel cache folder `cache` when there is one, its
/// kernels bounded to `limit` bytes ([`kernel_cache_limit`]: the CLI reads it once per command).
pub fn open_renderer(
    options: &GpuOptions,
    (cache, limit): (Option<&Path>, u64),
) -> sdfmarch::render::Result<VulkanRenderer> {
    let mut r = match cache {
        Some(dir) => VulkanRenderer::with_cache_dir(options, dir)?,
        None => VulkanRenderer::new(options)?,
    };
    r.set_kernel_cache_limit(limit);
    Ok(r)
}

/// The kernel cache's bound for a command with the cache folder `cache`: `SDFMARCH_CACHE_MAX_MIB`
/// (refused by name when it is not a whole number of MiB), read only where there is a folder.
pub fn cache_limit(cache: Option<&Path>) -> Result<u64> {
    Ok(match cache {
        Some(_) => kernel_cache_limit()?,
        None => DEFAULT_KERNEL_CACHE_BYTES,
    })
}

/// What a frame of `renderers` is a render of: `meta` (the first device's), but for devices
/// of different drivers, whose device and driver information name every device
/// (`mosaic of 2 devices: A + B`), so that `merge` and `compare` do not take the mosaic for a
/// render of the first device.
pub fn mosaic_meta(renderers: &[&VulkanRenderer], mut meta: FrameMeta) -> FrameMeta {
    let infos: Vec<&DeviceInfo> = renderers.iter().map(|r| r.context().info()).collect();
    if infos.iter().all(|d| same_driver(d, infos[0])) {
        return meta;
    }
    let join = |f: &dyn Fn(&DeviceInfo) -> String| {
        infos.iter().map(|d| f(d)).collect::<Vec<_>>().join(" + ")
    };
    meta.device = format!(
        "mosaic of {} devices: {}",
        infos.len(),
        join(&|d| d.name.clone())
    );
    // Each device's driver words whole ("llvmpipe Mesa 22.3.6 …"), not the names of all, then
    // the informations of all, which read as one device's.
    meta.driver = join(&|d| d.driver());
    meta.driver_info = String::new();
    meta.driver_version = join(&|d| d.driver_version.clone());
    meta.device_uuid = join(&|d| d.device_uuid.clone());
    meta
}

/// Whether the devices of a render run different drivers.
pub fn is_mixed(r: &MultiRendered) -> bool {
    r.shares
        .iter()
        .any(|s| !same_driver(&s.device, &r.shares[0].device))
}

/// The summary's line of one device: its tiles, pixels, GPU time and Mrays/s of the time it was
/// busy; with the tiles it rendered when the devices are of different drivers (`mixed`).
pub fn share_line(position: usize, s: &DeviceShare, total_tiles: usize, mixed: bool) -> String {
    let gpu = s.gpu_ns.map_or("no timestamps".to_string(), |g| {
        format!("GPU {:.3} s", g * 1e-9)
    });
    let which = if s.tiles.is_empty() {
        "; idle: the image has fewer tiles than devices".to_string()
    } else if mixed {
        format!("; tiles {}", ranges(&s.tiles))
    } else {
        String::new()
    };
    format!(
        "device {position} {}: {} of {total_tiles} tiles, {} pixels, {gpu}, {:.2} Mrays/s (busy \
         {:.3} s){which}",
        short(&s.device),
        s.tiles.len(),
        s.pixels,
        s.mrays_per_s(),
        s.busy.as_secs_f64(),
    )
}

/// Tile indices as sorted ranges: `0-3,7,9-10`.
pub fn ranges(tiles: &[usize]) -> String {
    let mut t = tiles.to_vec();
    t.sort_unstable();
    let mut out: Vec<String> = Vec::new();
    let mut i = 0;
    while i < t.len() {
        let mut j = i;
        while j + 1 < t.len() && t[j + 1] == t[j] + 1 {
            j += 1;
        }
        out.push(if i == j {
            t[i].to_string()
        } else {
            format!("{}-{}", t[i], t[j])
        });
        i = j + 1;
    }
    out.join(",")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tile_ranges_are_sorted_and_joined() {
        assert_eq!(ranges(&[9, 0, 1, 2, 3, 7, 10]), "0-3,7,9-10");
        assert_eq!(ranges(&[]), "");
    }

    #[test]
    fn device_lists_parse_and_refuse_duplicates() {
        assert_eq!("all".parse(), Ok(DeviceChoice::All));
        assert_eq!("0, 2".parse(), Ok(DeviceChoice::List(vec![0, 2])));
        assert_eq!("1".parse(), Ok(DeviceChoice::One(DeviceSelector::Index(1))));
        let dup = "0,0".parse::<DeviceChoice>().unwrap_err();
        assert!(dup.contains("device 0 is given twice"), "{dup}");
        let name = "0,llvm".parse::<DeviceChoice>().unwrap_err();
        assert!(name.contains("'llvm' is not a device index"), "{name}");
        assert_eq!(
            "LLVM 15.0.6, 256 bits".parse(),
            Ok(DeviceChoice::One(DeviceSelector::Name(
                "LLVM 15.0.6, 256 bits".into()
            )))
        );
    }
}
