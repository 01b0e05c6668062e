//! Records read back from the device, into host memory: into one record per pixel
//! ([`GpuRender::records`]), or decoded straight into the channels of a [`Frame`] (a whole
//! image's, rows in parallel, or one reused tile's for a stream), so a frame costs its own
//! memory and no copy of the records besides.

use rayon::prelude::*;

use super::rect::TileRect;
use super::tiles::TilePlan;
use super::timing::Timing;
use crate::abi::{
    COLOUR_RECORD_BYTES, ColourRecord, PIXEL_RECORD_BYTES, PixelRecord, RecordLayout,
};
use crate::frame::{Frame, Outcome};

/// A finished render: the records of the whole image and its times.
#[derive(Debug, Clone, PartialEq)]
pub struct GpuRender {
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// One record per pixel, row-major from the top-left pixel.
    pub records: Vec<PixelRecord>,
    /// The plan it was rendered with.
    pub plan: TilePlan,
    /// Times.
    pub timing: Timing,
}

/// A finished render decoded straight into a frame ([`super::Context::render_frame`]): the
/// frame of the image and its times.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameRender {
    /// The image, every channel.
    pub frame: Frame,
    /// The plan it was rendered with.
    pub plan: TilePlan,
    /// Times.
    pub timing: Timing,
}

/// A code the ABI does not define (a kernel bug) reads as out of steps, as it always did.
fn outcome(code: u32) -> Outcome {
    Outcome::from_code(code).unwrap_or(Outcome::MaxSteps)
}

impl GpuRender {
    /// The records as a [`Frame`].
    pub fn to_frame(&self) -> Frame {
        let mut f = Frame::new(self.width, self.height);
        let r = &self.records;
        // Each channel filled in parallel.
        rayon::join(
            || {
                rayon::join(
                    || f.color.par_iter_mut().zip(r).for_each(|(c, r)| *c = r.rgba),
                    || {
                        f.depth.par_iter_mut().zip(r).for_each(|(d, r)| *d = r.t);
                        f.normal
                            .par_iter_mut()
                            .zip(r)
                            .for_each(|(n, r)| *n = r.normal);
                    },
                )
            },
            || {
                rayon::join(
                    || {
                        f.steps
                            .par_iter_mut()
                            .zip(r)
                            .for_each(|(s, r)| *s = r.steps)
                    },
                    || {
                        f.material
                            .par_iter_mut()
                            .zip(r)
                            .for_each(|(m, r)| *m = r.material);
                        f.outcome
                            .par_iter_mut()
                            .zip(r)
                            .for_each(|(o, r)| *o = outcome(r.outcome));
                    },
                )
            },
        );
        f
    }
}

/// Copies a tile's records (row stride = tile width, as the ABI says) into the frame's records.
pub(super) fn copy_tile(bytes: &[u8], rect: TileRect, width: u32, records: &mut [PixelRecord]) {
    let rb = PIXEL_RECORD_BYTES as usize;
    let row_bytes = rect.w as usize * rb;
    for r in 0..rect.h as usize {
        let src = &bytes[r * row_bytes..(r + 1) * row_bytes];
        let start = (rect.y as usize + r) * width as usize + rect.x as usize;
        let dst = &mut records[start..start + rect.w as usize];
        for (d, c) in dst.iter_mut().zip(src.chunks_exact(rb)) {
            *d = PixelRecord::decode(c);
        }
    }
}

/// Makes `frame` a `w`×`h` frame with the channels a kernel writing `record`s fills, keeping
/// its vectors' memory (its pixels are left as they were or defaulted: the caller writes every
/// one).
pub(super) fn reshape(frame: &mut Frame, w: u32, h: u32, record: RecordLayout) {
    let n = w as usize * h as usize;
    frame.width = w;
    frame.height = h;
    frame.color.resize(n, [0.0; 4]);
    frame.steps.resize(n, 0);
    frame.outcome.resize(n, Outcome::Far);
    match record {
        RecordLayout::Full => {
            frame.depth.resize(n, 0.0);
            frame.normal.resize(n, [0.0; 3]);
            frame.material.resize(n, crate::frame::NO_MATERIAL);
        }
        RecordLayout::Colour => frame.drop_surface(),
    }
}

/// A frame of `w`×`h` with the channels a kernel writing `record`s fills.
pub(super) fn frame_for(w: u32, h: u32, record: RecordLayout) -> Frame {
    match record {
        RecordLayout::Full => Frame::new(w, h),
        RecordLayout::Colour => Frame::colour_only(w, h),
    }
}

/// One row of every channel of a frame (the surface channels empty in a colour-only frame).
struct RowMut<'a> {
    color: &'a mut [[f32; 4]],
    depth: &'a mut [f32],
    normal: &'a mut [[f32; 3]],
    steps: &'a mut [u32],
    material: &'a mut [u32],
    outcome: &'a mut [Outcome],
}

impl RowMut<'_> {
    /// Decodes the records `bytes` into the row's pixels from column `x` on.
    fn decode(&mut self, x: usize, bytes: &[u8], record: RecordLayout) {
        match record {
            RecordLayout::Full => {
                for (k, c) in bytes.chunks_exact(PIXEL_RECORD_BYTES as usize).enumerate() {
                    let r = PixelRecord::decode(c);
                    let i = x + k;
                    self.color[i] = r.rgba;
                    self.depth[i] = r.t;
                    self.normal[i] = r.normal;
                    self.steps[i] = r.steps;
                    self.material[i] = r.material;
                    self.outcome[i] = outcome(r.outcome);
                }
            }
            RecordLayout::Colour => {
                // Zipped slices, not indices: no bounds checks in the loop.
                let records = bytes.chunks_exact(COLOUR_RECORD_BYTES as usize);
                let n = records.len();
                let pixels = self.color[x..x + n]
                    .iter_mut()
                    .zip(&mut self.steps[x..x + n])
                    .zip(&mut self.outcome[x..x + n]);
                for (((color, steps), out), c) in pixels.zip(records) {
                    let r = ColourRecord::decode(c);
                    *color = r.rgba();
                    *steps = r.steps();
                    *out = outcome(r.outcome());
                }
            }
        }
    }
}

/// Rows `top..bottom` of `frame`, each borrowed apart.
fn rows_mut(frame: &mut Frame, top: u32, bottom: u32) -> Vec<RowMut<'_>> {
    let w = frame.width as usize;
    let span = top as usize * w..bottom as usize * w;
    if !frame.has_surface() {
        return frame.color[span.clone()]
            .chunks_mut(w)
            .zip(frame.steps[span.clone()].chunks_mut(w))
            .zip(frame.outcome[span].chunks_mut(w))
            .map(|((color, steps), outcome)| RowMut {
                color,
                depth: &mut [],
                normal: &mut [],
                steps,
                material: &mut [],
                outcome,
            })
            .collect();
    }
    frame.color[span.clone()]
        .chunks_mut(w)
        .zip(frame.depth[span.clone()].chunks_mut(w))
        .zip(frame.normal[span.clone()].chunks_mut(w))
        .zip(frame.steps[span.clone()].chunks_mut(w))
        .zip(frame.material[span.clone()].chunks_mut(w))
        .zip(frame.outcome[span].chunks_mut(w))
        .map(
            |(((((color, depth), normal), steps), material), outcome)| RowMut {
                color,
                depth,
                normal,
                steps,
                material,
                outcome,
            },
        )
        .collect()
}

/// Decodes the `record`s of `tiles` into `frame` at their places, rows in parallel: each tile's
/// records start at its byte offset in `bytes`, row stride its width (as the ABI says). The
/// frame has the channels the records fill ([`frame_for`], [`reshape`]).
pub(super) fn decode_tiles(
    frame: &mut Frame,
    bytes: &[u8],
    tiles: &[(usize, TileRect)],
    record: RecordLayout,
) {
    let (Some(top), Some(bottom)) = (
        tiles.iter().map(|(_, r)| r.y).min(),
        tiles.iter().map(|(_, r)| r.y + r.h).max(),
    ) else {
        return;
    };
    debug_assert_eq!(frame.has_surface(), record == RecordLayout::Full);
    let rb = record.bytes() as usize;
    rows_mut(frame, top, bottom)
        .into_par_iter()
        .enumerate()
        .for_each(|(k, mut row)| {
            let y = top + k as u32;
            for &(offset, rect) in tiles.iter().filter(|(_, r)| (r.y..r.y + r.h).contains(&y)) {
                let start = offset + (y - rect.y) as usize * rect.w as usize * rb;
                row.decode(
                    rect.x as usize,
                    &bytes[start..start + rect.w as usize * rb],
                    record,
                );
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Records whose every field says which pixel of the image it is.
    fn record(i: u32) -> PixelRecord {
        let f = i as f32;
        PixelRecord {
            rgba: [f, f + 0.25, f + 0.5, 1.0],
            t: f * 2.0,
            steps: i,
            material: i * 3,
            outcome: i % 5,
            normal: [f, -f, 0.5],
            pad: 0.0,
        }
    }

    /// The records' bytes as the kernel writes them ([`PixelRecord::encode`]).
    fn bytes(records: &[PixelRecord]) -> Vec<u8> {
        records.iter().flat_map(PixelRecord::encode).collect()
    }

    #[test]
    fn tiles_decoded_into_a_frame_equal_the_records_frame() {
        let (w, h) = (7u32, 5u32);
        let all: Vec<PixelRecord> = (0..w * h).map(record).collect();
        let mut records = vec![PixelRecord::default(); all.len()];
        let whole_tile = TileRect { x: 0, y: 0, w, h };
        copy_tile(&bytes(&all), whole_tile, w, &mut records);
        assert_eq!(records, all);
        let whole = GpuRender {
            width: w,
            height: h,
            records: all.clone(),
            plan: super::super::tiles::plan_tiles(
                w,
                h,
                [1, 1],
                &Default::default(),
                &super::super::tiles::PlanLimits::VULKAN_MINIMUM,
            )
            .unwrap(),
            timing: super::super::Timing {
                tile_ns: None,
                gpu_sum_ns: None,
                gpu_span_ns: None,
                wall: Default::default(),
                setup: Default::default(),
                fence_wait: Default::default(),
                readback: Default::default(),
                tiles: 1,
                batches: 1,
            },
        }
        .to_frame();
        assert_eq!(
            whole.outcome[4],
            Outcome::MaxSteps,
            "code 4 is not the ABI's"
        );
        assert_eq!(whole.material[2], 6);
        // Two tiles of a batch side by side and one below, each in its own stretch of bytes
        // laid out with the tile's width as row stride, at offsets with a gap between.
        let rects = [
            TileRect {
                x: 0,
                y: 0,
                w: 4,
                h: 3,
            },
            TileRect {
                x: 4,
                y: 0,
                w: 3,
                h: 3,
            },
            TileRect {
                x: 0,
                y: 3,
                w: 7,
                h: 2,
            },
        ];
        let (mut buf, mut tiles) = (Vec::new(), Vec::new());
        for rect in rects {
            tiles.push((buf.len(), rect));
            for y in rect.y..rect.y + rect.h {
                let row = (y * w + rect.x) as usize;
                buf.extend(bytes(&all[row..row + rect.w as usize]));
            }
            buf.extend([0u8; 48]);
        }
        let mut frame = Frame::new(w, h);
        decode_tiles(&mut frame, &buf, &tiles[..2], RecordLayout::Full);
        decode_tiles(&mut frame, &buf, &tiles[2..], RecordLayout::Full);
        assert_eq!(frame, whole);
        // A reused tile frame, reshaped from larger to smaller and back.
        let mut tile = Frame::new(0, 0);
        for &(offset, rect) in [tiles[2], tiles[1], tiles[2]].iter() {
            reshape(&mut tile, rect.w, rect.h, RecordLayout::Full);
            let at = TileRect { x: 0, y: 0, ..rect };
            decode_tiles(&mut tile, &buf, &[(offset, at)], RecordLayout::Full);
            for y in 0..rect.h {
                for x in 0..rect.w {
                    let i = tile.index(x, y);
                    let j = whole.index(rect.x + x, rect.y + y);
                    assert_eq!(tile.color[i], whole.color[j]);
                    assert_eq!(tile.outcome[i], whole.outcome[j]);
                    assert_eq!(tile.steps[i], whole.steps[j]);
                }
            }
        }
    }

    #[test]
    fn colour_records_decode_into_a_frame_without_surface_channels() {
        let (w, h) = (5u32, 3u32);
        let record = |i: u32| ColourRecord {
            rgb: [i as f32, 0.5, -1.0],
            ends: (i * 7) << crate::abi::COLOUR_RECORD_STEP_SHIFT | (i % 4),
        };
        // Two tiles: the left 2 columns, then the right 3, each with its own row stride.
        let rects = [
            TileRect {
                x: 0,
                y: 0,
                w: 2,
                h,
            },
            TileRect {
                x: 2,
                y: 0,
                w: 3,
                h,
            },
        ];
        let (mut buf, mut tiles) = (Vec::new(), Vec::new());
        for rect in rects {
            tiles.push((buf.len(), rect));
            for y in 0..h {
                for x in rect.x..rect.x + rect.w {
                    buf.extend(record(y * w + x).encode());
                }
            }
        }
        let mut frame = frame_for(w, h, RecordLayout::Colour);
        decode_tiles(&mut frame, &buf, &tiles, RecordLayout::Colour);
        assert!(!frame.has_surface());
        assert!(frame.depth.is_empty() && frame.normal.is_empty() && frame.material.is_empty());
        for i in 0..w * h {
            let k = i as usize;
            let hit = i % 4 == 0;
            assert_eq!(
                frame.color[k],
                [i as f32, 0.5, -1.0, if hit { 1.0 } else { 0.0 }]
            );
            assert_eq!(frame.steps[k], i * 7);
            assert_eq!(frame.outcome[k] as u32, i % 4);
        }
        // A tile frame reused across the layouts takes each one's channels.
        let mut tile = Frame::new(4, 4);
        reshape(&mut tile, 2, 3, RecordLayout::Colour);
        assert!(!tile.has_surface() && tile.len() == 6);
        reshape(&mut tile, 2, 3, RecordLayout::Full);
        assert!(tile.has_surface());
    }

    #[test]
    fn rows_decoded_in_parallel_equal_records_decoded_one_by_one_on_any_pool() {
        // An image taller and wider than a pool has threads, cut into tiles of uneven sizes
        // (as a plan's edge tiles are), decoded in pools of 1, 2, 3 and 8 threads: every pixel
        // where one record decoded by itself puts it.
        let (w, h) = (203u32, 61u32);
        let (xs, ys) = ([0u32, 64, 128, 192, w], [0u32, 16, 32, 48, 60, h]);
        let mut rects = Vec::new();
        for y in ys.windows(2) {
            for x in xs.windows(2) {
                let (x, y) = ((x[0], x[1] - x[0]), (y[0], y[1] - y[0]));
                rects.push(TileRect {
                    x: x.0,
                    y: y.0,
                    w: x.1,
                    h: y.1,
                });
            }
        }
        let colour = |i: u32| ColourRecord {
            rgb: [i as f32 * 0.5, -(i as f32), 0.25],
            ends: (i % 1000) << crate::abi::COLOUR_RECORD_STEP_SHIFT | (i % 4),
        };
        for layout in [RecordLayout::Full, RecordLayout::Colour] {
            let encode = |i: u32| match layout {
                RecordLayout::Full => record(i).encode().to_vec(),
                RecordLayout::Colour => colour(i).encode().to_vec(),
            };
            let (mut buf, mut tiles) = (Vec::new(), Vec::new());
            for &rect in rects.iter().rev() {
                tiles.push((buf.len(), rect));
                for y in rect.y..rect.y + rect.h {
                    (rect.x..rect.x + rect.w).for_each(|x| buf.extend(encode(y * w + x)));
                }
            }
            let mut want = frame_for(w, h, layout);
            let rb = layout.bytes() as usize;
            for i in 0..w * h {
                let mut row = rows_mut(&mut want, i / w, i / w + 1).pop().unwrap();
                row.decode((i % w) as usize, &encode(i)[..rb], layout);
            }
            for threads in [1, 2, 3, 8] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut frame = frame_for(w, h, layout);
                pool.install(|| decode_tiles(&mut frame, &buf, &tiles, layout));
                assert!(frame == want, "{layout:?}, {threads} threads");
            }
        }
    }
}
