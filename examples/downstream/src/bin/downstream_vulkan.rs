//! A scene read from RON and rendered on the best Vulkan device, then checked against the CPU
//! reference: `downstream_vulkan SCENE.ron [OUT.png]`.

use sdfmarch::{GpuOptions, Precision, Scene, VulkanRenderer, VulkanSettings};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .ok_or("usage: downstream_vulkan SCENE.ron [OUT.png]")?;
    let out = args
        .next()
        .unwrap_or_else(|| "downstream-vulkan.png".into());
    let scene = Scene::from_ron_file(&path)?;
    let renderer = VulkanRenderer::new(&GpuOptions::default())?;
    let settings = VulkanSettings::default();
    let (w, h) = (96, 72);
    let gpu = renderer.render(&scene, w, h, &settings, &mut |_done, _total| {})?;
    if let Some(e) = renderer.loop_limit_error(&gpu.frame) {
        return Err(e.into());
    }
    let cpu = sdfmarch::render_cpu(&scene, w, h, Precision::F32, &|_row| {})?;
    let agree = (0..gpu.frame.len())
        .filter(|&i| gpu.frame.outcome[i] == cpu.frame.outcome[i])
        .count();
    if agree * 100 < gpu.frame.len() * 99 {
        return Err(format!(
            "GPU and CPU disagree on how {} of {} rays end",
            gpu.frame.len() - agree,
            gpu.frame.len()
        )
        .into());
    }
    sdfmarch::frame::output::write_image(&gpu.frame, scene.exposure as f32, out.as_ref())?;
    println!(
        "vulkan: {w}x{h} on {}, compile {:.3} s, render {:.3} s, \
         {agree} of {} rays end as on the CPU -> {out}",
        renderer.context().info().name,
        gpu.compile.as_secs_f64(),
        gpu.wall.as_secs_f64(),
        gpu.frame.len()
    );
    Ok(())
}
