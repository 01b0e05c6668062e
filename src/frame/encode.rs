//! Streaming image encoders: rows go into the file as they come, so an image of any size is
//! written with only the rows in flight in memory.
//!
//! - **PNG** (the `png` crate's `StreamWriter`): 8-bit RGB, one row at a time, with an `sRGB`
//!   chunk (rendering intent perceptual), compressed as [`PngCompression`] says (by default
//!   `fast`: fdeflate, the `image` crate's default). The stored value of a channel is the seed's tone map
//!   of the linear value, `round(255 · (1 − exp(−exposure · c)))` ([`crate::frame::tone_map`]),
//!   taken as the display-encoded (sRGB) signal: the tone curve is the transfer, no second
//!   sRGB curve is applied on top (docs/scale.md, "Images").
//! - **EXR** (the `exr` crate's block writer): scanline blocks of 16 rows, ZIP16 compressed
//!   (lossless), increasing line order; channels, sorted as EXR wants them: `A`, `B`, `G`, `R`
//!   (linear f32, alpha 1 where a ray hit), `depth` (f32, the distance along the ray where
//!   marching ended), `material` (u32: the material id, `u32::MAX` for a miss), `normal.X`,
//!   `normal.Y`, `normal.Z` (f32: the world-space unit normal of the shaded hit, zeros on a
//!   miss; one layer `normal` in OpenEXR's `layer.channel` naming), `outcome`, `steps` (u32: the
//!   outcome code 0 hit, 1 far, 2 out of steps, 3 loop limit; the marching steps).
//!
//! The bytes depend only on the pixels, never on how the rows were grouped into bands: the PNG
//! encoder is fed one row per write and the EXR encoder assembles its own 16-row blocks, so a
//! frame written at once and one streamed band by band, or merged from shards, are the same
//! file.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use exr::block::writer::ChunksWriter;
use exr::block::{BlockIndex, UncompressedBlock};
use exr::meta::attribute::{ChannelDescription, LineOrder, SampleType};
use exr::meta::header::Header;
use exr::meta::{BlockDescription, Headers};
use exr::prelude::{Compression, SmallVec, Text, Vec2};
use image::ImageFormat;

use super::stream::BandSink;
use super::target::{OutputError, Result, image_format, write_atomic};
use super::{Frame, ToneMapU8};

/// How hard the PNG encoder compresses (lossless in every case: the pixels are the same).
/// Measured on the seed at 1024×768 (docs/bench.md): `fast` 258 kB in 2 ms, `balanced` 154 kB
/// in 34 ms, `best` slower still for a few per cent less.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
pub enum PngCompression {
    /// fdeflate, tuned for PNG: an order of magnitude faster than zlib's default level at
    /// 1.7× the size (the `image` crate's default, and the first release's files).
    #[default]
    Fast,
    /// zlib's default level 6 (flate2).
    Balanced,
    /// zlib's level 9 (flate2).
    Best,
}

impl PngCompression {
    fn png(self) -> png::Compression {
        match self {
            PngCompression::Fast => png::Compression::Fast,
            PngCompression::Balanced => png::Compression::Balanced,
            PngCompression::Best => png::Compression::High,
        }
    }
}

/// Rows per EXR block (ZIP16).
const EXR_LINES: u32 = 16;

/// The EXR channels, in the (sorted) order of the file.
pub const EXR_CHANNELS: [&str; 11] = [
    "A", "B", "G", "R", "depth", "material", "normal.X", "normal.Y", "normal.Z", "outcome", "steps",
];

/// Writes the image at `path` (PNG or EXR by its extension, [`image_format`]) from the rows
/// `produce` gives the sink it is handed, top to bottom, each once, `width` pixels wide, `height`
/// rows in all; a PNG tone-mapped at `exposure` and compressed as `png` says. The file is
/// written atomically ([`write_atomic`]): when `produce` fails, or gives too few rows, nothing is
/// left at `path` and its error is returned.
pub fn write_streamed<T, E: From<OutputError>>(
    path: &Path,
    (width, height): (u32, u32),
    (exposure, png): (f32, PngCompression),
    produce: impl FnOnce(&mut dyn BandSink) -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let format = image_format(path)?;
    let mut produce = Some(produce);
    let mut produced: Option<std::result::Result<T, E>> = None;
    let written = write_atomic(path, |tmp| {
        let file = File::create(tmp).map_err(|e| e.to_string())?;
        let mut once = Some(produce.take().ok_or("written twice")?);
        let mut run = |sink: &mut dyn BandSink| {
            let Some(produce) = once.take() else {
                return false;
            };
            let r = produce(sink);
            let ok = r.is_ok();
            produced = Some(r);
            ok
        };
        match format {
            // The PNG encoder writes whole chunks: no buffer needed (nor one whose drop would
            // swallow an error).
            ImageFormat::OpenExr => write_exr(BufWriter::new(file), width, height, &mut run),
            _ => write_png_rows(file, (width, height), (exposure, png), &mut run),
        }
    });
    match (produced, written) {
        (Some(Err(e)), _) => Err(e),
        (_, Err(e)) => Err(e.into()),
        (Some(Ok(t)), Ok(())) => Ok(t),
        (None, Ok(())) => Err(OutputError::Stream("nothing was rendered".into()).into()),
    }
}

/// Writes a whole frame as PNG (tone-mapped, [`PngCompression::default`]) or EXR (every
/// channel), by the extension.
pub fn write_frame_image(frame: &Frame, exposure: f32, path: &Path) -> Result<()> {
    let look = (exposure, PngCompression::default());
    write_streamed(path, (frame.width, frame.height), look, |sink| {
        sink.band(0, frame)
    })
}

fn failed(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// Checks at the end that every row came.
fn check_rows(done: u32, height: u32) -> std::result::Result<(), String> {
    if done == height {
        Ok(())
    } else {
        Err(format!("{done} of {height} rows were written"))
    }
}

/// The PNG encoder of 8-bit RGB rows, with the sRGB chunk.
fn png_stream<W: Write + 'static>(
    out: W,
    (width, height): (u32, u32),
    compression: PngCompression,
) -> std::result::Result<png::StreamWriter<'static, W>, String> {
    let mut enc = png::Encoder::new(out, width, height);
    enc.set_color(png::ColorType::Rgb);
    enc.set_depth(png::BitDepth::Eight);
    enc.set_source_srgb(png::SrgbRenderingIntent::Perceptual);
    enc.set_compression(compression.png());
    enc.write_header()
        .and_then(|w| w.into_stream_writer())
        .map_err(failed)
}

/// Writes 8-bit RGB pixels (`width × height × 3` bytes, row-major) as PNG with the sRGB chunk
/// ([`PngCompression::default`]).
pub fn write_png_rgb8(
    out: impl Write + 'static,
    width: u32,
    height: u32,
    rgb: &[u8],
) -> Result<()> {
    let err = |m: String| OutputError::Stream(m);
    let mut w = png_stream(out, (width, height), PngCompression::default()).map_err(err)?;
    let row = width as usize * 3;
    for r in rgb.chunks(row.max(1)).take(height as usize) {
        w.write_all(r).map_err(|e| err(e.to_string()))?;
    }
    w.finish().map_err(|e| err(e.to_string()))
}

/// Tone-mapped rows into a PNG stream: the rows handed on together are tone-mapped in
/// parallel, then compressed in order.
struct PngRows<W: Write + 'static> {
    writer: Option<png::StreamWriter<'static, W>>,
    tone: ToneMapU8,
    rgb: Vec<u8>,
    done: u32,
    height: u32,
}

impl<W: Write + 'static> BandSink for PngRows<W> {
    fn band(&mut self, y: u32, band: &Frame) -> Result<()> {
        self.bands(y, &[band])
    }

    fn bands(&mut self, _y: u32, bands: &[&Frame]) -> Result<()> {
        let rows: u32 = bands.iter().map(|b| b.height).sum();
        if u64::from(self.done) + u64::from(rows) > u64::from(self.height) {
            return Err(OutputError::Stream("more rows than the image has".into()));
        }
        let width = bands.first().map_or(0, |b| b.width as usize);
        if width == 0 {
            self.done += rows;
            return Ok(());
        }
        self.rgb.resize(rows as usize * width * 3, 0);
        tone_map_rows(&mut self.rgb, bands, width, &self.tone);
        let writer = self.writer.as_mut().expect("open until finished");
        writer
            .write_all(&self.rgb)
            .map_err(|e| OutputError::Stream(e.to_string()))?;
        self.done += rows;
        Ok(())
    }
}

/// The 8-bit tone-mapped RGB ([`super::tone_map_u8`], by the table `q`) of `bands` (each
/// `width` wide) into `rgb`, row by row in parallel.
pub(super) fn tone_map_rows(rgb: &mut [u8], bands: &[&Frame], width: usize, q: &ToneMapU8) {
    use rayon::prelude::*;
    let q = |v: f32| q.get(v);
    let src: Vec<&[[f32; 4]]> = bands
        .iter()
        .flat_map(|b| b.color.chunks(width.max(1)))
        .collect();
    rgb.par_chunks_mut(width * 3)
        .zip(src)
        .for_each(|(out, row)| {
            for (d, c) in out.chunks_exact_mut(3).zip(row) {
                d.copy_from_slice(&[q(c[0]), q(c[1]), q(c[2])]);
            }
        });
}

fn write_png_rows<W: Write + 'static>(
    out: W,
    (width, height): (u32, u32),
    (exposure, compression): (f32, PngCompression),
    run: &mut dyn FnMut(&mut dyn BandSink) -> bool,
) -> std::result::Result<(), String> {
    let mut sink = PngRows {
        writer: Some(png_stream(out, (width, height), compression)?),
        tone: ToneMapU8::new(exposure),
        rgb: Vec::new(),
        done: 0,
        height,
    };
    if !run(&mut sink) {
        return Err("the render failed".into());
    }
    check_rows(sink.done, height)?;
    let writer = sink.writer.take().expect("open until finished");
    writer.finish().map_err(failed)
}

/// The EXR header of a frame: scanline blocks, ZIP16, increasing lines, [`EXR_CHANNELS`].
fn exr_header(width: u32, height: u32) -> Header {
    let channels: SmallVec<[ChannelDescription; 5]> = EXR_CHANNELS
        .iter()
        .map(|&name| {
            let float = !matches!(name, "material" | "outcome" | "steps");
            let ty = if float {
                SampleType::F32
            } else {
                SampleType::U32
            };
            ChannelDescription::new(name, ty, !matches!(name, "B" | "G" | "R"))
        })
        .collect();
    Header::new(
        Text::from("sdfmarch"),
        (width as usize, height as usize),
        channels,
    )
    .with_encoding(
        Compression::ZIP16,
        BlockDescription::ScanLines,
        LineOrder::Increasing,
    )
}

/// Rows gathered into 16-row blocks, each compressed and written when complete.
struct ExrRows<'w, W: std::io::Write + std::io::Seek> {
    writer: &'w mut exr::block::writer::ChunkWriter<W>,
    headers: &'w [Header],
    block: Frame,
    lines: u32,
    done: u32,
    height: u32,
}

impl<W: std::io::Write + std::io::Seek> ExrRows<'_, W> {
    fn emit(&mut self) -> Result<()> {
        let (w, n) = (self.block.width as usize, self.lines as usize);
        let y = self.done - self.lines;
        let b = &self.block;
        let mut data = Vec::with_capacity(w * n * 4 * EXR_CHANNELS.len());
        for r in 0..n {
            let px = r * w..(r + 1) * w;
            for c in [3, 2, 1, 0] {
                b.color[px.clone()]
                    .iter()
                    .for_each(|v| data.extend_from_slice(&v[c].to_ne_bytes()));
            }
            b.depth[px.clone()]
                .iter()
                .for_each(|v| data.extend_from_slice(&v.to_ne_bytes()));
            b.material[px.clone()]
                .iter()
                .for_each(|v| data.extend_from_slice(&v.to_ne_bytes()));
            for c in 0..3 {
                b.normal[px.clone()]
                    .iter()
                    .for_each(|v| data.extend_from_slice(&v[c].to_ne_bytes()));
            }
            b.outcome[px.clone()]
                .iter()
                .for_each(|v| data.extend_from_slice(&(*v as u32).to_ne_bytes()));
            b.steps[px]
                .iter()
                .for_each(|v| data.extend_from_slice(&v.to_ne_bytes()));
        }
        let block = UncompressedBlock {
            index: BlockIndex {
                layer: 0,
                pixel_position: Vec2(0, y as usize),
                pixel_size: Vec2(w, n),
                level: Vec2(0, 0),
            },
            data,
        };
        let err = |e: exr::error::Error| OutputError::Stream(e.to_string());
        let chunk = block.compress_to_chunk(self.headers).map_err(err)?;
        self.writer
            .write_chunk((y / EXR_LINES) as usize, chunk)
            .map_err(err)?;
        self.lines = 0;
        Ok(())
    }
}

impl<W: std::io::Write + std::io::Seek> BandSink for ExrRows<'_, W> {
    fn band(&mut self, _y: u32, band: &Frame) -> Result<()> {
        if !band.has_surface() {
            return Err(OutputError::NoSurface("an EXR".into()));
        }
        for r in 0..band.height {
            if self.done == self.height {
                return Err(OutputError::Stream("more rows than the image has".into()));
            }
            let w = band.width as usize;
            let row = r as usize * w..(r as usize + 1) * w;
            self.block.copy_pixels(self.lines as usize * w, band, row);
            self.lines += 1;
            self.done += 1;
            if self.lines == EXR_LINES || self.done == self.height {
                self.emit()?;
            }
        }
        Ok(())
    }
}

fn write_exr<W: Write + std::io::Seek>(
    out: W,
    width: u32,
    height: u32,
    run: &mut dyn FnMut(&mut dyn BandSink) -> bool,
) -> std::result::Result<(), String> {
    let headers: Headers = SmallVec::from_elem(exr_header(width, height), 1);
    let kept = headers.clone();
    let mut rows_done = 0;
    exr::block::write(out, headers, true, |_meta, writer| {
        let mut sink = ExrRows {
            writer,
            headers: &kept,
            block: Frame::new(width, EXR_LINES.min(height)),
            lines: 0,
            done: 0,
            height,
        };
        let ok = run(&mut sink);
        rows_done = sink.done;
        if !ok {
            Err(exr::error::Error::Aborted)
        } else if let Err(short) = check_rows(sink.done, height) {
            Err(exr::error::Error::Invalid(short.into()))
        } else {
            Ok(())
        }
    })
    .map_err(|e| match e {
        exr::error::Error::Aborted => "the render failed".to_string(),
        e => e.to_string(),
    })?;
    check_rows(rows_done, height)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::stream::band_of;

    /// The 8-bit RGB pixels of a PNG file.
    fn decoded(path: &Path) -> (u32, u32, Vec<u8>) {
        let dec = png::Decoder::new(std::io::BufReader::new(File::open(path).unwrap()));
        let mut r = dec.read_info().unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    #[test]
    fn every_png_compression_keeps_the_pixels() {
        let dir = tempfile::tempdir().unwrap();
        let mut f = Frame::new(67, 29);
        for (i, c) in f.color.iter_mut().enumerate() {
            let x = (i % 67) as f32;
            *c = [
                x * 0.02,
                (i as f32 * 0.37).sin().abs(),
                1.0 / (x + 1.0),
                1.0,
            ];
        }
        f.color[5] = [f32::NAN, f32::INFINITY, -1.0, 1.0];
        let mut files = Vec::new();
        for png in [
            PngCompression::Fast,
            PngCompression::Balanced,
            PngCompression::Best,
        ] {
            let path = dir.path().join(format!("{png:?}.png"));
            write_streamed(&path, (67, 29), (0.8, png), |sink| sink.band(0, &f)).unwrap();
            files.push((png, std::fs::read(&path).unwrap().len(), decoded(&path)));
        }
        let q = |v: f32| crate::frame::tone_map_u8(v, 0.8);
        let want: Vec<u8> = f
            .color
            .iter()
            .flat_map(|c| [q(c[0]), q(c[1]), q(c[2])])
            .collect();
        for (png, bytes, (w, h, rgb)) in &files {
            assert_eq!((*w, *h), (67, 29), "{png:?}");
            assert!(rgb == &want, "{png:?}: the pixels changed");
            assert!(*bytes > 0);
        }
        // The harder settings compress this image at least as well as the fast one.
        assert!(
            files[1].1 <= files[0].1 && files[2].1 <= files[1].1,
            "{:?}",
            files.iter().map(|f| f.1).collect::<Vec<_>>()
        );
    }

    #[test]
    fn bands_handed_on_together_are_tone_mapped_as_one_by_one() {
        // Rows in one call (a tile row completed), in several, and one band: the same pixels,
        // those of the whole frame's tone map; more rows than the image has are refused.
        let dir = tempfile::tempdir().unwrap();
        let (w, h) = (37, 11);
        let mut f = Frame::new(w, h);
        for (i, c) in f.color.iter_mut().enumerate() {
            *c = [
                (i as f32 * 0.013).fract() * 3.0,
                (i % 7) as f32 * 0.2,
                0.5,
                1.0,
            ];
        }
        let rows: Vec<Frame> = (0..h)
            .map(|y| super::super::stream::band_of(&f, y, 1))
            .collect();
        let refs: Vec<&Frame> = rows.iter().collect();
        let want = super::super::output::to_rgb8(&f, 1.3).into_raw();
        let fast = (1.3, PngCompression::Fast);
        type Produce<'a> = &'a dyn Fn(&mut dyn BandSink) -> Result<()>;
        let ways: [(&str, Produce); 3] = [
            ("all rows at once", &|s| s.bands(0, &refs)),
            ("in three calls", &|s| {
                s.bands(0, &refs[..4])?;
                s.bands(4, &refs[4..5])?;
                s.bands(5, &refs[5..])
            }),
            ("one band", &|s| s.band(0, &f)),
        ];
        for (how, produce) in ways {
            let path = dir.path().join("b.png");
            write_streamed(&path, (w, h), fast, |s| produce(s)).unwrap();
            assert!(
                decoded(&path) == (w, h, want.clone()),
                "{how}: the pixels changed"
            );
        }
        let path = dir.path().join("over.png");
        let over = write_streamed(&path, (w, h - 1), fast, |s| s.bands(0, &refs));
        assert!(over.is_err() && !path.exists());
    }

    #[test]
    fn rows_tone_mapped_in_parallel_equal_pixels_tone_mapped_one_by_one_on_any_pool() {
        // Bands of uneven heights (a tile row and the image's last, shorter one), mapped in
        // pools of 1, 2 and 7 threads: every byte that pixel's own tone map gives.
        let (w, h) = (45u32, 23u32);
        let mut f = Frame::new(w, h);
        for (i, c) in f.color.iter_mut().enumerate() {
            let v = i as f32;
            *c = [(v * 0.37).sin() * 2.0, (v * 0.011).fract(), v * 1e-3, 1.0];
        }
        let bands = [band_of(&f, 0, 16), band_of(&f, 16, 7)];
        let refs: Vec<&Frame> = bands.iter().collect();
        let want: Vec<u8> = f
            .color
            .iter()
            .flat_map(|c| c[..3].iter().map(|&v| crate::frame::tone_map_u8(v, 0.8)))
            .collect();
        for threads in [1, 2, 7] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut rgb = vec![0u8; want.len()];
            let q = crate::frame::ToneMapU8::new(0.8);
            pool.install(|| tone_map_rows(&mut rgb, &refs, w as usize, &q));
            assert!(rgb == want, "{threads} threads");
        }
    }

    #[test]
    fn a_failed_or_short_stream_leaves_the_previous_file_and_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        for name in ["out.png", "out.exr"] {
            let path = dir.path().join(name);
            std::fs::write(&path, b"the previous image").unwrap();
            // The render fails after a row: its error comes back, the file is untouched.
            let look = (1.0, PngCompression::default());
            let err = write_streamed(&path, (4, 3), look, |sink| {
                sink.band(0, &Frame::new(4, 1))?;
                Err::<(), _>(OutputError::Stream("the device was lost".into()))
            })
            .unwrap_err();
            assert!(err.to_string().contains("device was lost"), "{err}");
            // Too few rows: refused, naming the count.
            let err = write_streamed(&path, (4, 3), look, |sink| sink.band(0, &Frame::new(4, 2)))
                .unwrap_err();
            assert!(err.to_string().contains("2 of 3 rows"), "{name}: {err}");
            assert_eq!(std::fs::read(&path).unwrap(), b"the previous image");
            // Rows in bands of any height give the same bytes as the whole frame at once.
            let mut f = Frame::new(5, 37);
            for (i, c) in f.color.iter_mut().enumerate() {
                *c = [i as f32 * 0.01, 0.5, 1.0 / (i as f32 + 1.0), 1.0];
            }
            for (i, n) in f.normal.iter_mut().enumerate() {
                *n = [0.0, (i as f32).sin(), (i as f32).cos()];
            }
            write_frame_image(&f, 1.0, &path).unwrap();
            let whole = std::fs::read(&path).unwrap();
            write_streamed(&path, (5, 37), look, |sink| {
                for (y, n) in [(0, 3), (3, 17), (20, 1), (21, 16)] {
                    sink.band(y, &band_of(&f, y, n))?;
                }
                Ok::<(), OutputError>(())
            })
            .unwrap();
            assert!(
                std::fs::read(&path).unwrap() == whole,
                "{name}: banding changed the bytes"
            );
        }
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }
}
