//! Host memory of repeated renders in one process (issue 16, item 4):
//! `cargo run --release --example host_buffers [WxH] [RENDERS]` renders the seed scene
//! `RENDERS` times (10 by default) at `WxH` (1024x768 by default) on the default device, after
//! one render that warms the kernel, and prints for each render path the minor page faults
//! (`/proc/self/stat`) and the wall time of every render: median and range.
//!
//! Paths: `renderer` is [`VulkanRenderer::render`] (what `sdfmarch render` does); `records` is
//! `Context::render` then `GpuRender::to_frame` (records read back, then the frame); `frame` is
//! `Context::render_frame` (the frame decoded from the read-back buffers directly). `PATHS`
//! (comma-separated) picks the paths and their order.
use std::time::Instant;

use sdfmarch::gpu::{Context, GpuOptions};
use sdfmarch::scene::Scene;
use sdfmarch::{Frame, VulkanRenderer, VulkanSettings};

/// Minor page faults of this process so far (field 10 of `/proc/self/stat`).
fn minor_faults() -> u64 {
    let stat = std::fs::read_to_string("/proc/self/stat").expect("/proc/self/stat");
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &stat[stat.rfind(')').expect("stat's command") + 2..];
    rest.split(' ')
        .nth(7)
        .and_then(|f| f.parse().ok())
        .expect("minflt")
}

fn summary(name: &str, faults: &[u64], ms: &[f64]) {
    let mut f = faults.to_vec();
    f.sort_unstable();
    let mut t = ms.to_vec();
    t.sort_by(f64::total_cmp);
    let mid = t.len() / 2;
    println!(
        "{name:>9}: minor faults/render median {} (range {}..{}), wall ms median {:.1} (range {:.1}..{:.1})",
        f[mid],
        f[0],
        f[f.len() - 1],
        t[mid],
        t[0],
        t[t.len() - 1]
    );
}

fn measure(name: &str, n: usize, mut render: impl FnMut() -> Frame) -> Frame {
    let (mut faults, mut ms) = (Vec::new(), Vec::new());
    let mut last = render();
    for _ in 0..n {
        drop(last);
        let (f0, t0) = (minor_faults(), Instant::now());
        last = render();
        ms.push(t0.elapsed().as_secs_f64() * 1e3);
        faults.push(minor_faults() - f0);
    }
    summary(name, &faults, &ms);
    last
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (w, h) = args
        .first()
        .and_then(|a| a.split_once('x'))
        .map(|(w, h)| (w.parse().expect("width"), h.parse().expect("height")))
        .unwrap_or((1024, 768));
    let n: usize = args.get(1).map_or(10, |a| a.parse().expect("renders"));
    let renderer = VulkanRenderer::new(&GpuOptions::default()).expect("a Vulkan device");
    let scene = Scene::seed();
    let settings = VulkanSettings::default();
    let ctx: &Context = renderer.context();
    println!("{w}x{h}, {n} renders per path on {}", ctx.info().name);
    let (kernel, _, _) = renderer.prepare(&scene, &settings).expect("kernel");
    let flags = sdfmarch::codegen::runtime_flags(&scene.analyse(), &scene);
    let config = settings.dispatch(flags);
    let paths = std::env::var("PATHS").unwrap_or_else(|_| "renderer,records,frame".into());
    let mut frames = Vec::new();
    for path in paths.split(',') {
        frames.push(match path {
            "renderer" => measure(path, n, || {
                renderer
                    .render(&scene, w, h, &settings, &mut |_, _| {})
                    .expect("render")
                    .frame
            }),
            "records" => measure(path, n, || {
                ctx.render(&kernel, w, h, &config, &mut |_, _| {})
                    .expect("render")
                    .to_frame()
            }),
            "frame" => measure(path, n, || {
                ctx.render_frame(&kernel, w, h, &config, &mut |_, _| {})
                    .expect("render")
                    .frame
            }),
            other => panic!("no path {other}"),
        });
    }
    assert!(
        frames.windows(2).all(|p| p[0] == p[1]),
        "the paths drew different frames"
    );
    let stats = ctx.memory_stats();
    let live = ctx.live_objects();
    println!(
        "device buffers: live {} bytes, peak {} bytes; {} buffers created in all",
        stats.live_buffer_bytes,
        stats.peak_buffer_bytes,
        live.created(sdfmarch::gpu::ObjectKind::Buffer)
    );
}
