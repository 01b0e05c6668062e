//! Multi-device renders ([`render_multi`]): the tiles of one image shared among several Vulkan
//! devices. Each device compiles the scene's kernel itself (its own SPIR-V cache and pipeline),
//! then one thread per device pulls the next tile of a shared queue (an atomic counter over the
//! image's tiles, row-major) until none is left, and sends each finished tile to the caller's
//! thread, which hands it to the one sink (tiles arrive in any order: the sink, e.g. an
//! [`crate::frame::stream::Assembler`], orders them). Every pixel is computed from its place in
//! the whole image, so devices of one driver give the frame of a single-device render; devices
//! of different drivers give a mosaic of the drivers' pixels ([`same_driver`]).

use std::ops::Range;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc::{SyncSender, sync_channel};
use std::time::{Duration, Instant};

use super::vulkan::Prepared;
use super::{KernelSource, RenderError, Result, VulkanRenderer, VulkanSettings};
use crate::frame::Frame;
use crate::frame::stream::TileSink;
use crate::gpu::{DeviceInfo, GpuError, TileRect};
use crate::scene::Scene;

/// What one device of a multi-device render did.
#[derive(Debug, Clone)]
pub struct DeviceShare {
    /// Its place in the render's device list.
    pub position: usize,
    /// The device.
    pub device: DeviceInfo,
    /// The tiles it rendered, as indices into the image's tiles (row-major over the grid of
    /// [`MultiRendered::tile`]), in the order it rendered them.
    pub tiles: Vec<usize>,
    /// Pixels of those tiles.
    pub pixels: u64,
    /// Pixels of its tiles the driver did not let the kernel finish (its loop limit).
    pub loop_limited: usize,
    /// Summed GPU time of its tiles (timestamps), when the device has them.
    pub gpu_ns: Option<f64>,
    /// Host wall time it spent rendering its tiles (the first pull to the last tile sent).
    pub busy: Duration,
    /// Scene → SPIR-V on this device's renderer (zero when cached).
    pub compile: Duration,
    /// SPIR-V → pipeline (zero when cached).
    pub pipeline: Duration,
    /// The new pipeline's warm-up dispatch (zero when cached).
    pub warmup: Duration,
    /// Where its SPIR-V came from.
    pub kernel_source: KernelSource,
}

impl DeviceShare {
    /// Million rays (pixels) per second of [`DeviceShare::busy`].
    pub fn mrays_per_s(&self) -> f64 {
        self.pixels as f64 / self.busy.as_secs_f64().max(f64::MIN_POSITIVE) / 1e6
    }
}

/// A finished multi-device render.
#[derive(Debug, Clone)]
pub struct MultiRendered {
    /// Each device's share, in the order the renderers were given.
    pub shares: Vec<DeviceShare>,
    /// The tile size of the queue (the settings' tile clamped to the image).
    pub tile: [u32; 2],
    /// Tiles in the queue.
    pub tiles: usize,
    /// Wall time of the render after every device was ready (compilation excluded).
    pub render: Duration,
    /// Wall time until every device was ready (compile, pipeline and warm-up, devices one after
    /// another).
    pub ready: Duration,
}

/// Whether two devices run the same driver (its ID, name, information and version, and the
/// device's name): devices of one driver compute the same pixels, so a render shared among them
/// is a single-device render's frame; any other mix is a mosaic of drivers.
pub fn same_driver(a: &DeviceInfo, b: &DeviceInfo) -> bool {
    a.driver_id == b.driver_id
        && a.driver_name == b.driver_name
        && a.driver_info == b.driver_info
        && a.driver_version == b.driver_version
        && a.name == b.name
}

/// The tiles of rows `rows` of a `width`-wide image, row-major.
#[derive(Debug, Clone, Copy)]
struct Grid {
    width: u32,
    y0: u32,
    rows: u32,
    tile: [u32; 2],
    tiles_x: u32,
    tiles: usize,
}

impl Grid {
    fn new(width: u32, rows: &Range<u32>, tile: [u32; 2]) -> Grid {
        let n = rows.end.saturating_sub(rows.start);
        let tile = [tile[0].clamp(1, width.max(1)), tile[1].clamp(1, n.max(1))];
        let tiles_x = width.div_ceil(tile[0]);
        let tiles = tiles_x as usize * n.div_ceil(tile[1]) as usize;
        Grid {
            width,
            y0: rows.start,
            rows: n,
            tile,
            tiles_x,
            tiles: if width == 0 || n == 0 { 0 } else { tiles },
        }
    }

    /// Tile `i`, at its place in the image.
    fn rect(&self, i: usize) -> TileRect {
        let (tx, ty) = (
            (i % self.tiles_x as usize) as u32,
            (i / self.tiles_x as usize) as u32,
        );
        let (x, y) = (tx * self.tile[0], ty * self.tile[1]);
        TileRect {
            x,
            y: self.y0 + y,
            w: self.tile[0].min(self.width - x),
            h: self.tile[1].min(self.rows - y),
        }
    }
}

/// The shared queue: the next tile, and whether to stop (a device or the sink failed).
struct Queue {
    next: AtomicUsize,
    stop: AtomicBool,
    tiles: usize,
}

impl Queue {
    fn pull(&self) -> Option<usize> {
        if self.stop.load(Ordering::Relaxed) {
            return None;
        }
        let i = self.next.fetch_add(1, Ordering::Relaxed);
        (i < self.tiles).then_some(i)
    }
}

/// A finished tile: the device, the tile's index and its pieces at their places in the image.
type Done = (usize, usize, Vec<(u32, u32, Frame)>);

/// Collects the pieces of one region render (one tile, unless the device split it).
struct Pieces(Vec<(u32, u32, Frame)>);

impl TileSink for Pieces {
    fn tile(&mut self, x: u32, y: u32, tile: &Frame) -> crate::frame::output::Result<()> {
        self.0.push((x, y, tile.clone()));
        Ok(())
    }
}

/// Renders rows `rows` of a `width`×`height` image of `scene` on every renderer, sharing the
/// tiles of `settings.tile` among them (see the module documentation), each tile handed to
/// `sink` as it is done; `progress(tiles_done, tiles_total)` is called on the caller's thread.
/// Each device has `settings.in_flight` threads pulling tiles (one tile in flight each, so the
/// device renders one while the host reads another back), and device `d` starts with tile `d`,
/// so each device gets work when there are at least as many tiles as devices. A device's
/// failure stops the others and is returned naming the device ([`RenderError::OnDevice`]); no
/// renderer at all is refused ([`GpuError::InvalidDispatch`]).
pub fn render_multi(
    renderers: &[&VulkanRenderer],
    scene: &Scene,
    (width, height): (u32, u32),
    rows: Range<u32>,
    settings: &VulkanSettings,
    sink: &mut dyn TileSink,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<MultiRendered> {
    if renderers.is_empty() {
        return Err(GpuError::InvalidDispatch(
            "a render shared among devices needs at least one device".into(),
        )
        .into());
    }
    let start = Instant::now();
    let mut prepared = Vec::with_capacity(renderers.len());
    for (d, r) in renderers.iter().enumerate() {
        prepared.push(
            r.prepared(scene, settings)
                .map_err(|e| on_device(d, r, e))?,
        );
    }
    let ready = start.elapsed();
    let grid = Grid::new(width, &rows, settings.tile);
    let queue = Queue {
        next: AtomicUsize::new(renderers.len()),
        stop: AtomicBool::new(false),
        tiles: grid.tiles,
    };
    let workers = settings.in_flight.max(1) as usize;
    let started = Instant::now();
    let results: Mutex<Vec<Result<DeviceShare>>> = Mutex::new(Vec::new());
    let (tx, rx) = sync_channel::<Done>(2 * renderers.len() * workers);
    let mut sink_error = None;
    std::thread::scope(|s| {
        for (d, (r, p)) in renderers.iter().zip(&prepared).enumerate() {
            for w in 0..workers {
                let tx = tx.clone();
                let (queue, results) = (&queue, &results);
                let job = DeviceJob {
                    renderer: r,
                    prepared: p,
                    settings,
                    size: (width, height),
                    grid,
                    queue,
                };
                s.spawn(move || {
                    let first = if w == 0 {
                        (d < grid.tiles).then_some(d)
                    } else {
                        queue.pull()
                    };
                    let share = job.run(d, first, &tx);
                    if share.is_err() {
                        queue.stop.store(true, Ordering::Relaxed);
                    }
                    results.lock().expect("results lock").push(share);
                });
            }
        }
        drop(tx);
        let mut done = 0;
        for (_, _, pieces) in rx {
            if sink_error.is_some() {
                continue;
            }
            for (x, y, frame) in &pieces {
                if let Err(e) = sink.tile(*x, *y, frame) {
                    sink_error = Some(e);
                    queue.stop.store(true, Ordering::Relaxed);
                    break;
                }
            }
            done += 1;
            progress(done, grid.tiles);
        }
    });
    let render = started.elapsed();
    if let Some(e) = sink_error {
        return Err(GpuError::from(e).into());
    }
    let parts = results.into_inner().expect("results lock");
    Ok(MultiRendered {
        shares: merge_shares(renderers.len(), parts)?,
        tile: grid.tile,
        tiles: grid.tiles,
        render,
        ready,
    })
}

/// The workers' shares merged per device (the first error, by device, when any failed).
fn merge_shares(devices: usize, parts: Vec<Result<DeviceShare>>) -> Result<Vec<DeviceShare>> {
    let mut parts: Vec<(usize, DeviceShare)> = parts
        .into_iter()
        .map(|p| p.map(|s| (s.position, s)))
        .collect::<Result<_>>()?;
    parts.sort_by_key(|(d, _)| *d);
    let mut out: Vec<DeviceShare> = Vec::with_capacity(devices);
    for (d, s) in parts {
        match out.get_mut(d) {
            Some(m) => {
                m.tiles.extend(&s.tiles);
                m.pixels += s.pixels;
                m.loop_limited += s.loop_limited;
                m.gpu_ns = m.gpu_ns.zip(s.gpu_ns).map(|(a, b)| a + b);
                m.busy = m.busy.max(s.busy);
            }
            None => out.push(s),
        }
    }
    Ok(out)
}

/// `e` of device `d`, naming it.
fn on_device(d: usize, r: &VulkanRenderer, e: RenderError) -> RenderError {
    let info = r.context().info();
    RenderError::OnDevice {
        position: d,
        index: info.index,
        device: format!("{} ({})", info.name, info.driver()),
        error: Box::new(e),
    }
}

/// One device's part of a multi-device render (one of its workers).
#[derive(Clone, Copy)]
struct DeviceJob<'a> {
    renderer: &'a VulkanRenderer,
    prepared: &'a Prepared,
    settings: &'a VulkanSettings,
    size: (u32, u32),
    grid: Grid,
    queue: &'a Queue,
}

impl DeviceJob<'_> {
    /// Renders tile `first`, then pulls tiles until the queue is empty (or stopped), rendering
    /// each and sending it on, as device `d`.
    fn run(&self, d: usize, first: Option<usize>, tx: &SyncSender<Done>) -> Result<DeviceShare> {
        let start = Instant::now();
        let info = self.renderer.context().info();
        let p = self.prepared;
        let mut share = DeviceShare {
            position: d,
            device: info.clone(),
            tiles: Vec::new(),
            pixels: 0,
            loop_limited: 0,
            gpu_ns: info.timestamps.then_some(0.0),
            busy: Duration::ZERO,
            compile: p.compile,
            pipeline: p.pipeline,
            warmup: p.warmup,
            kernel_source: p.source,
        };
        let config = self.settings.dispatch(p.flags);
        let mut next = first;
        while let Some(i) = next {
            let rect = self.grid.rect(i);
            let mut pieces = Pieces(Vec::new());
            let timing = self
                .renderer
                .context()
                .render_region(&p.kernel, self.size, rect, &config, &mut pieces)
                .map_err(|e| on_device(d, self.renderer, e.into()))?;
            share.tiles.push(i);
            share.pixels += u64::from(rect.w) * u64::from(rect.h);
            share.loop_limited += pieces
                .0
                .iter()
                .map(|(_, _, f)| f.loop_limited())
                .sum::<usize>();
            if let (Some(sum), Some(g)) = (share.gpu_ns.as_mut(), timing.gpu_sum_ns) {
                *sum += g;
            }
            if tx.send((d, i, pieces.0)).is_err() {
                break;
            }
            next = self.queue.pull();
        }
        share.busy = start.elapsed();
        Ok(share)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_grid_covers_the_rows_once() {
        let g = Grid::new(96, &(8..64), [16, 20]);
        assert_eq!(g.tile, [16, 20]);
        assert_eq!(g.tiles, 6 * 3);
        let mut covered = vec![0u8; 96 * 64];
        for i in 0..g.tiles {
            let r = g.rect(i);
            for y in r.y..r.y + r.h {
                for x in r.x..r.x + r.w {
                    covered[(y * 96 + x) as usize] += 1;
                }
            }
        }
        assert!(covered[..8 * 96].iter().all(|&c| c == 0));
        assert!(covered[8 * 96..].iter().all(|&c| c == 1));
        assert_eq!(
            g.rect(17),
            TileRect {
                x: 80,
                y: 48,
                w: 16,
                h: 16
            }
        );
    }

    #[test]
    fn a_tile_larger_than_the_image_is_the_image() {
        let g = Grid::new(10, &(0..7), [256, 256]);
        assert_eq!((g.tile, g.tiles), ([10, 7], 1));
        assert_eq!(Grid::new(10, &(3..3), [4, 4]).tiles, 0);
    }
}
