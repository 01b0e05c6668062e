//! Saved frames as sides: the metadata a render writes with its frame
//! ([`crate::frame::codec::FrameMeta`]), and a `file:` side read back and refused when it is of
//! another scene, size or settings than the comparison.

use std::path::Path;

use crate::frame::codec::{self, FrameMeta};
use crate::precision::Precision;
use crate::render::{DeviceInfo, VulkanSettings};
use crate::report::common::schema::Device;
use crate::scene::Scene;

use super::*;

/// The host's name (for frames rendered on several machines), empty when unknown.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_default()
}

/// The metadata of a render's frame (`sdfmarch render --frame`): the scene, the backend and
/// precision, and for a Vulkan render its device, driver and settings.
pub fn render_meta(
    scene_name: &str,
    scene: &Scene,
    precision: Precision,
    vulkan: Option<(&DeviceInfo, &VulkanSettings)>,
) -> FrameMeta {
    let mut m = FrameMeta {
        scene: scene_name.to_string(),
        scene_hash: format!("{:016x}", scene.content_hash()),
        backend: if vulkan.is_some() { "vulkan" } else { "cpu" }.into(),
        precision: precision.to_string(),
        sdfmarch_version: env!("CARGO_PKG_VERSION").to_string(),
        host: host_name(),
        ..FrameMeta::default()
    };
    match vulkan {
        Some((d, s)) => {
            m.kernel = s.variant.name().to_string();
            m.soft_builtins = s.soft_builtins.name().to_string();
            m.workgroup = s.workgroup;
            m.tile = s.tile;
            m.device = d.name.clone();
            m.device_type = d.device_type.clone();
            m.driver = d.driver_name.clone();
            m.driver_info = d.driver_info.clone();
            m.driver_version = d.driver_version.clone();
            m.api_version = d.api_version.clone();
            m.device_uuid = d.device_uuid.clone();
            m.subgroup_size = d.subgroup_size;
        }
        None => {
            m.device =
                crate::report::common::machine::cpu_model().unwrap_or_else(|| "host CPU".into());
            m.device_type = "host".into();
            m.driver = "sdfmarch CPU reference".into();
            m.driver_info = format!("{}-{}", std::env::consts::ARCH, std::env::consts::OS);
            m.driver_version = env!("CARGO_PKG_VERSION").into();
        }
    }
    m
}

/// Why a saved frame cannot be compared with this comparison's renders: each thing that differs,
/// named with both values; empty when it fits.
pub fn mismatches(
    meta: &FrameMeta,
    width: u32,
    height: u32,
    scene: (&str, &Scene),
    settings: &CompareSettings,
) -> Vec<String> {
    let mut out = Vec::new();
    let hash = format!("{:016x}", scene.1.content_hash());
    if meta.scene_hash != hash {
        out.push(format!(
            "scene: the frame is of '{}' (hash {}), this comparison renders '{}' (hash {hash})",
            meta.scene, meta.scene_hash, scene.0
        ));
    }
    if (width, height) != (settings.width, settings.height) {
        out.push(format!(
            "size: the frame is {width}x{height}, this comparison renders {}x{}",
            settings.width, settings.height
        ));
    }
    if meta.backend == "vulkan" {
        let want = [
            ("precision", settings.precision.to_string(), &meta.precision),
            ("kernel", settings.kernel.name().to_string(), &meta.kernel),
            (
                "software builtins",
                settings.soft_builtins.name().to_string(),
                &meta.soft_builtins,
            ),
        ];
        for (what, want, got) in want {
            if *got != want {
                out.push(format!(
                    "{what}: the frame was rendered with {got}, this comparison's Vulkan sides \
                     with {want}"
                ));
            }
        }
    }
    out
}

/// Reads a `file:` side: the frame and its description from its metadata; refuses a frame
/// without metadata or one that does not fit the comparison, naming what differs.
pub(super) fn read_side(
    path: &Path,
    side: &Side,
    (scene_name, scene): (&str, &Scene),
    settings: &CompareSettings,
) -> std::result::Result<SideRender, String> {
    let (frame, meta) = codec::read_frame_file_with_meta(path).map_err(|e| e.to_string())?;
    let meta = meta.ok_or_else(|| {
        format!(
            "{} has no metadata (a frame of format 1, or written without it), so nothing says \
             which scene and settings it is of; write it with `sdfmarch render --frame`",
            path.display()
        )
    })?;
    let bad = mismatches(
        &meta,
        frame.width,
        frame.height,
        (scene_name, scene),
        settings,
    );
    if !bad.is_empty() {
        return Err(format!(
            "{} does not fit this comparison: {}",
            path.display(),
            bad.join("; ")
        ));
    }
    let mut r = SideRender::from_frame(0, &side.label, frame);
    let i = &mut r.info;
    i.spec = side.spec.clone();
    i.backend = format!("file ({})", meta.backend);
    i.precision = meta
        .precision
        .parse::<Precision>()
        .unwrap_or(settings.precision);
    // A frame file records the fields of its device that identify it and its driver.
    i.device = Device {
        name: meta.device.clone(),
        device_type: meta.device_type.clone(),
        driver_name: meta.driver.clone(),
        driver_info: meta.driver_info.clone(),
        driver_version: meta.driver_version.clone(),
        api_version: meta.api_version.clone(),
        device_uuid: meta.device_uuid.clone(),
        subgroup_size: meta.subgroup_size,
        ..Device::default()
    };
    i.frame = Some(meta);
    Ok(r)
}
