//! Streaming frames: tiles arrive in any order, whole rows leave in order, and only the rows in
//! flight are in host memory.
//!
//! A backend hands finished tiles to a [`TileSink`]; the [`Assembler`] is one: it keeps the rows
//! that are not complete yet and passes each row, once every tile of it has arrived and every
//! row above it has gone, to a [`BandSink`] (an image encoder, [`Stats`], a partial frame file,
//! or several at once through [`Tee`]). A *band* is a [`Frame`] of `width × n` pixels whose top
//! row is row `y` of the image.
//!
//! ```
//! use sdfmarch::frame::Frame;
//! use sdfmarch::frame::stream::{Assembler, Collect, TileSink};
//!
//! let mut whole = Collect::new(4, 2);
//! let mut a = Assembler::new(4, 0..2, &mut whole);
//! let mut right = Frame::new(2, 2);
//! right.steps = vec![1, 2, 3, 4];
//! a.tile(2, 0, &right).unwrap(); // the right half first: nothing is complete yet
//! assert_eq!(a.rows_pending(), 2);
//! a.tile(0, 0, &Frame::new(2, 2)).unwrap();
//! a.finish().unwrap();
//! assert_eq!(whole.into_frame().steps, vec![0, 0, 1, 2, 0, 0, 3, 4]);
//! ```

use std::collections::BTreeMap;
use std::ops::Range;

use super::target::{OutputError, Result};
use super::{Frame, Outcome};

/// Receives whole rows of an image, top to bottom, each row exactly once.
pub trait BandSink {
    /// Rows `y .. y + band.height` of the image (`band.width` is the image's width).
    fn band(&mut self, y: u32, band: &Frame) -> Result<()>;

    /// Consecutive bands at once, the first at row `y`, each below the one before: by default
    /// each in turn to [`BandSink::band`]; a sink with work to share over threads (the PNG
    /// encoder's tone map) takes them together. The [`Assembler`] hands on every row that a
    /// tile completes in one call.
    fn bands(&mut self, y: u32, bands: &[&Frame]) -> Result<()> {
        let mut at = y;
        for band in bands {
            self.band(at, band)?;
            at += band.height;
        }
        Ok(())
    }
}

/// Receives finished tiles, in any order.
pub trait TileSink {
    /// The tile whose top-left pixel is (`x`, `y`) of the image.
    fn tile(&mut self, x: u32, y: u32, tile: &Frame) -> Result<()>;
}

/// One row being assembled, with the number of its pixels filled so far.
struct Row {
    pixels: Frame,
    filled: u32,
    covered: Vec<bool>,
}

/// Turns tiles in any order into rows in order ([`TileSink`] → [`BandSink`]), holding only the
/// rows that are not complete yet or wait for a row above them. A row handed on is kept for
/// the next row begun, so a render allocates (and the system zeroes) only as many rows as are
/// ever pending at once, not one per row of the image.
pub struct Assembler<'s> {
    width: u32,
    rows: Range<u32>,
    next: u32,
    pending: BTreeMap<u32, Row>,
    spare: Vec<Row>,
    sink: &'s mut dyn BandSink,
}

impl<'s> Assembler<'s> {
    /// An assembler of rows `rows` (of an image `width` wide) into `sink`.
    pub fn new(width: u32, rows: Range<u32>, sink: &'s mut dyn BandSink) -> Assembler<'s> {
        Assembler {
            width,
            next: rows.start,
            rows,
            pending: BTreeMap::new(),
            spare: Vec::new(),
            sink,
        }
    }

    /// Rows held (begun, or complete but waiting for a row above).
    pub fn rows_pending(&self) -> usize {
        self.pending.len()
    }

    /// Checks that every row arrived and went to the sink.
    pub fn finish(self) -> Result<()> {
        if self.next == self.rows.end && self.pending.is_empty() {
            Ok(())
        } else {
            Err(stream_err(format!(
                "rows {}..{} were not complete when the render ended",
                self.next, self.rows.end
            )))
        }
    }

    /// Hands on every complete row below those handed on, in one [`BandSink::bands`].
    fn flush(&mut self) -> Result<()> {
        let mut ready = Vec::new();
        let mut y = self.next;
        while self
            .pending
            .get(&y)
            .is_some_and(|row| row.filled == self.width)
        {
            ready.push(self.pending.remove(&y).expect("the row just seen"));
            y += 1;
        }
        if ready.is_empty() {
            return Ok(());
        }
        let bands: Vec<&Frame> = ready.iter().map(|r| &r.pixels).collect();
        self.sink.bands(self.next, &bands)?;
        self.next = y;
        // Every pixel of a row is written once before it is handed on, so a spare row needs
        // only its coverage cleared.
        for mut row in ready {
            row.filled = 0;
            row.covered.fill(false);
            self.spare.push(row);
        }
        Ok(())
    }
}

impl TileSink for Assembler<'_> {
    fn tile(&mut self, x: u32, y: u32, tile: &Frame) -> Result<()> {
        let fits = u64::from(x) + u64::from(tile.width) <= u64::from(self.width)
            && y >= self.rows.start
            && u64::from(y) + u64::from(tile.height) <= u64::from(self.rows.end);
        if !fits || y < self.next {
            return Err(stream_err(format!(
                "a {}x{} tile at ({x}, {y}) lies outside rows {}..{} not yet written of a \
                 {}-pixel-wide image",
                tile.width, tile.height, self.next, self.rows.end, self.width
            )));
        }
        let w = tile.width as usize;
        for r in 0..tile.height {
            let spare = &mut self.spare;
            let width = self.width;
            let row = self.pending.entry(y + r).or_insert_with(|| {
                spare
                    .pop()
                    .filter(|row| row.pixels.has_surface() == tile.has_surface())
                    .unwrap_or_else(|| Row {
                        pixels: tile.blank_like(width, 1),
                        filled: 0,
                        covered: vec![false; width as usize],
                    })
            });
            let dst = x as usize..x as usize + w;
            if row.covered[dst.clone()].iter().any(|&c| c) {
                return Err(stream_err(format!("row {} received twice", y + r)));
            }
            row.covered[dst].fill(true);
            if row.pixels.has_surface() && !tile.has_surface() {
                return Err(stream_err(format!(
                    "row {} mixes tiles with and without surface channels",
                    y + r
                )));
            }
            let src = r as usize * w..(r as usize + 1) * w;
            row.pixels.copy_pixels(x as usize, tile, src);
            row.filled += tile.width;
        }
        self.flush()
    }
}

impl BandSink for Assembler<'_> {
    /// A band is a tile as wide as the image.
    fn band(&mut self, y: u32, band: &Frame) -> Result<()> {
        self.tile(0, y, band)
    }
}

fn stream_err(message: String) -> OutputError {
    OutputError::Stream(message)
}

/// The counts a report needs of a streamed frame: outcomes, pixels, non-finite channels,
/// steps.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Pixels per [`Outcome`] code (hit, far, out of steps, loop limit).
    pub outcomes: [usize; 4],
    /// Pixels seen.
    pub pixels: usize,
    /// Colour channels that are NaN or infinite.
    pub non_finite: usize,
    /// Sum of the step counts.
    pub steps: u64,
}

impl Stats {
    /// The stats of a whole frame.
    pub fn of(frame: &Frame) -> Stats {
        let mut s = Stats::default();
        s.add(frame);
        s
    }

    fn add(&mut self, band: &Frame) {
        for o in &band.outcome {
            self.outcomes[*o as usize] += 1;
        }
        self.pixels += band.len();
        self.non_finite += band.non_finite_count();
        self.steps += band.steps.iter().map(|&s| u64::from(s)).sum::<u64>();
    }

    fn sum(a: Stats, b: Stats) -> Stats {
        let mut outcomes = a.outcomes;
        for (o, n) in outcomes.iter_mut().zip(b.outcomes) {
            *o += n;
        }
        Stats {
            outcomes,
            pixels: a.pixels + b.pixels,
            non_finite: a.non_finite + b.non_finite,
            steps: a.steps + b.steps,
        }
    }

    /// Pixels the device did not compute ([`Outcome::LoopLimit`]).
    pub fn loop_limited(&self) -> usize {
        self.outcomes[Outcome::LoopLimit as usize]
    }
}

impl BandSink for Stats {
    fn band(&mut self, _y: u32, band: &Frame) -> Result<()> {
        self.add(band);
        Ok(())
    }

    /// Counted in parallel, band by band.
    fn bands(&mut self, _y: u32, bands: &[&Frame]) -> Result<()> {
        use rayon::prelude::*;
        let counted = bands
            .par_iter()
            .map(|b| Stats::of(b))
            .reduce(Stats::default, Stats::sum);
        *self = Stats::sum(*self, counted);
        Ok(())
    }
}

/// Several sinks fed the same rows, in order.
pub struct Tee<'a>(pub Vec<&'a mut dyn BandSink>);

impl BandSink for Tee<'_> {
    fn band(&mut self, y: u32, band: &Frame) -> Result<()> {
        self.0.iter_mut().try_for_each(|s| s.band(y, band))
    }

    fn bands(&mut self, y: u32, bands: &[&Frame]) -> Result<()> {
        self.0.iter_mut().try_for_each(|s| s.bands(y, bands))
    }
}

/// A whole frame in memory, filled band by band (for what needs every pixel at once: heat
/// maps normalised to the frame, `--frame`, the reports).
pub struct Collect {
    frame: Frame,
}

impl Collect {
    /// An empty `width × height` frame to fill.
    pub fn new(width: u32, height: u32) -> Collect {
        Collect {
            frame: Frame::new(width, height),
        }
    }

    /// The frame.
    pub fn into_frame(self) -> Frame {
        self.frame
    }
}

impl BandSink for Collect {
    fn band(&mut self, y: u32, band: &Frame) -> Result<()> {
        let start = self.frame.index(0, y);
        let n = band.len();
        if band.width != self.frame.width || start + n > self.frame.len() {
            return Err(stream_err(format!(
                "a {}x{} band at row {y} does not fit a {}x{} frame",
                band.width, band.height, self.frame.width, self.frame.height
            )));
        }
        // A frame collected from bands without surface channels has none either.
        if !band.has_surface() {
            self.frame.drop_surface();
        }
        self.frame.copy_pixels(start, band, 0..n);
        Ok(())
    }
}

/// Rows `y .. y + n` of a frame, as a band.
pub fn band_of(frame: &Frame, y: u32, n: u32) -> Frame {
    let a = frame.index(0, y);
    let b = frame.index(0, y + n);
    let mut band = frame.blank_like(frame.width, n);
    band.copy_pixels(0, frame, a..b);
    band
}

#[cfg(test)]
mod tests {
    use super::*;

    fn numbered(w: u32, h: u32) -> Frame {
        let mut f = Frame::new(w, h);
        for (i, s) in f.steps.iter_mut().enumerate() {
            *s = i as u32;
            f.normal[i] = [i as f32, 0.5, -1.0];
        }
        f
    }

    #[test]
    fn tiles_in_any_order_come_out_as_the_frame_in_row_order() {
        let whole = numbered(7, 5);
        let mut got = Collect::new(7, 5);
        let mut a = Assembler::new(7, 0..5, &mut got);
        // Tiles of 3x2 in reverse order: nothing leaves before the top-left tile arrives.
        let mut tiles = Vec::new();
        for ty in (0..5).step_by(2) {
            for tx in (0..7).step_by(3) {
                let (w, h) = (3.min(7 - tx), 2.min(5 - ty));
                let mut t = Frame::new(w, h);
                for r in 0..h {
                    for c in 0..w {
                        let (k, j) = ((r * w + c) as usize, whole.index(tx + c, ty + r));
                        t.steps[k] = whole.steps[j];
                        t.normal[k] = whole.normal[j];
                    }
                }
                tiles.push((tx, ty, t));
            }
        }
        for (x, y, t) in tiles.iter().rev() {
            a.tile(*x, *y, t).unwrap();
        }
        assert_eq!(a.rows_pending(), 0);
        a.finish().unwrap();
        assert_eq!(got.into_frame(), whole);
    }

    /// Records the rows of each call.
    #[derive(Default)]
    struct Calls(Vec<(u32, Vec<u32>)>);

    impl BandSink for Calls {
        fn band(&mut self, y: u32, band: &Frame) -> Result<()> {
            self.0.push((y, vec![band.height]));
            Ok(())
        }
        fn bands(&mut self, y: u32, bands: &[&Frame]) -> Result<()> {
            self.0.push((y, bands.iter().map(|b| b.height).collect()));
            Ok(())
        }
    }

    #[test]
    fn the_rows_a_tile_completes_are_handed_on_in_one_call() {
        // A 6x5 image in tiles of 3x2 (the last tile row 1 high), the right tiles first: each
        // left tile completes its two rows, handed on together; a lower tile row arriving
        // first waits for the rows above it, then all leave at once.
        let mut calls = Calls::default();
        let mut a = Assembler::new(6, 0..5, &mut calls);
        let t = |h| Frame::new(3, h);
        a.tile(3, 0, &t(2)).unwrap();
        a.tile(0, 0, &t(2)).unwrap();
        a.tile(3, 4, &t(1)).unwrap();
        a.tile(0, 4, &t(1)).unwrap();
        a.tile(3, 2, &t(2)).unwrap();
        a.tile(0, 2, &t(2)).unwrap();
        a.finish().unwrap();
        assert_eq!(calls.0, vec![(0, vec![1, 1]), (2, vec![1, 1, 1])]);
    }

    #[test]
    fn stats_counted_in_parallel_are_the_whole_frames() {
        let mut whole = numbered(9, 7);
        for (i, o) in whole.outcome.iter_mut().enumerate() {
            *o = [
                Outcome::Hit,
                Outcome::Far,
                Outcome::MaxSteps,
                Outcome::LoopLimit,
            ][i % 4];
            whole.color[i] = [i as f32, if i % 5 == 0 { f32::NAN } else { 0.0 }, 0.0, 1.0];
        }
        let mut stats = Stats::default();
        let mut a = Assembler::new(9, 0..7, &mut stats);
        for y in [0, 3, 6] {
            a.tile(0, y, &band_of(&whole, y, if y == 6 { 1 } else { 3 }))
                .unwrap();
        }
        a.finish().unwrap();
        assert_eq!(stats, Stats::of(&whole));
        assert_eq!(stats.outcomes, [16, 16, 16, 15]);
    }

    #[test]
    fn rows_handed_on_are_reused_and_carry_nothing_over() {
        // Tile rows in order: the rows of the first are reused by the later ones, whose pixels
        // (every channel) replace all of the old ones.
        let whole = numbered(7, 6);
        let mut got = Collect::new(7, 6);
        let mut a = Assembler::new(7, 0..6, &mut got);
        for ty in (0..6).step_by(2) {
            for tx in (0..7).step_by(3) {
                let w = 3.min(7 - tx);
                let mut t = Frame::new(w, 2);
                for r in 0..2 {
                    for c in 0..w {
                        let (k, j) = ((r * w + c) as usize, whole.index(tx + c, ty + r));
                        t.color[k] = [j as f32, 1.0, 2.0, 3.0];
                        t.depth[k] = j as f32 * 0.5;
                        t.steps[k] = whole.steps[j];
                        t.normal[k] = whole.normal[j];
                        t.material[k] = j as u32;
                        t.outcome[k] = Outcome::ALL[j % 4];
                    }
                }
                a.tile(tx, ty, &t).unwrap();
            }
        }
        // Two rows were ever made (a tile row's), each used three times.
        assert_eq!((a.pending.len(), a.spare.len()), (0, 2));
        a.finish().unwrap();
        let got = got.into_frame();
        for j in 0..42 {
            assert_eq!(got.color[j], [j as f32, 1.0, 2.0, 3.0]);
            assert_eq!(got.depth[j], j as f32 * 0.5);
            assert_eq!(
                (got.material[j], got.outcome[j]),
                (j as u32, Outcome::ALL[j % 4])
            );
        }
        assert_eq!((got.steps, got.normal), (whole.steps, whole.normal));
    }

    #[test]
    fn missing_overlapping_and_outside_tiles_are_refused() {
        let mut sink = Stats::default();
        let mut a = Assembler::new(4, 0..2, &mut sink);
        a.tile(0, 0, &Frame::new(4, 1)).unwrap();
        let e = a.tile(0, 0, &Frame::new(4, 1)).unwrap_err();
        assert!(e.to_string().contains("outside rows 1..2"), "{e}");
        assert!(a.tile(2, 1, &Frame::new(4, 1)).is_err());
        a.tile(0, 1, &Frame::new(2, 1)).unwrap();
        let e = a.tile(1, 1, &Frame::new(2, 1)).unwrap_err();
        assert!(e.to_string().contains("row 1 received twice"), "{e}");
        let e = a.finish().unwrap_err();
        assert!(e.to_string().contains("rows 1..2"), "{e}");
        assert_eq!(sink.pixels, 4);
    }

    /// Tiles without surface channels (a colour-record render) assemble into rows without
    /// them; a frame collected from such rows drops its own; the outputs that need depth,
    /// normals or materials refuse such a frame with an error, not a panic.
    #[test]
    fn colour_only_tiles_make_colour_only_rows_and_outputs_that_need_more_refuse_them() {
        let whole = {
            let mut f = Frame::colour_only(5, 3);
            for (i, s) in f.steps.iter_mut().enumerate() {
                *s = i as u32;
                f.color[i] = [i as f32, 0.0, 1.0, 1.0];
            }
            f
        };
        let mut collect = Collect::new(5, 3);
        let mut a = Assembler::new(5, 0..3, &mut collect);
        for (x, w) in [(3u32, 2u32), (0, 3)] {
            let mut t = Frame::colour_only(w, 3);
            for y in 0..3 {
                for k in 0..w {
                    let (i, j) = (t.index(k, y), whole.index(x + k, y));
                    t.steps[i] = whole.steps[j];
                    t.color[i] = whole.color[j];
                }
            }
            a.tile(x, 0, &t).unwrap();
        }
        a.finish().unwrap();
        let got = collect.into_frame();
        assert!(!got.has_surface());
        assert_eq!(got, whole);
        assert_eq!(band_of(&got, 1, 2).steps, whole.steps[5..].to_vec());
        // A full tile on a row begun without surface channels is refused.
        let mut sink = Collect::new(4, 1);
        let mut a = Assembler::new(4, 0..1, &mut sink);
        a.tile(0, 0, &Frame::colour_only(2, 1)).unwrap();
        assert!(
            a.tile(2, 0, &Frame::new(2, 1)).is_ok(),
            "fewer channels kept"
        );
        let mut a = Assembler::new(4, 0..1, &mut sink);
        a.tile(0, 0, &Frame::new(2, 1)).unwrap();
        let e = a.tile(2, 0, &Frame::colour_only(2, 1)).unwrap_err();
        assert!(e.to_string().contains("surface"), "{e}");

        let dir = tempfile::tempdir().unwrap();
        let aov = crate::frame::output::write_aov(
            &got,
            crate::frame::output::Aov::Depth,
            &dir.path().join("d.png"),
        );
        assert!(matches!(aov, Err(OutputError::NoSurface(_))), "{aov:?}");
        crate::frame::output::write_aov(
            &got,
            crate::frame::output::Aov::Steps,
            &dir.path().join("s.png"),
        )
        .unwrap();
        let exr = crate::frame::encode::write_frame_image(&got, 1.0, &dir.path().join("x.exr"));
        assert!(exr.is_err_and(|e| e.to_string().contains("has none")));
        assert!(!dir.path().join("x.exr").exists(), "nothing left behind");
        crate::frame::encode::write_frame_image(&got, 1.0, &dir.path().join("x.png")).unwrap();
        let file = crate::frame::codec::write_frame_file(&got, &dir.path().join("f.sdfframe"));
        assert!(file.is_err());
        assert!(crate::frame::diff::diff(&got, &Frame::new(5, 3), 0.0).is_err());
    }
}
