//! A shard's partial frame file (`render --shard I/N`) and the merge of the shards of a frame
//! into its image (`sdfmarch merge`).
//!
//! A render split into `N` shards gives shard `I` (1-based) a contiguous run of the frame's tile
//! rows ([`shard_rows`]: tile rows `⌊(I−1)·T/N⌋ .. ⌊I·T/N⌋` of the `T` rows of tiles of the tile
//! height), a pure function of the image height, the tile height and `I/N`. Its file holds those
//! rows, lossless, with what they are a render of ([`PartHeader`]: the shard, the image, the
//! tile size and the tile list, the exposure, and the [`FrameMeta`]: scene hash, backend,
//! precision, kernel, workgroup, device, driver). [`merge`] checks that the parts are the `N`
//! shards of one render, each once, and streams their rows, in order, into one image.
//!
//! Layout (format version 3), little-endian: the 8-byte magic `SDFMPRT3`, the header's length
//! (`u32`) and the header as UTF-8 JSON, then for each row, top to bottom: `width × 4` `f32`
//! RGBA, `width` `f32` depths, `width × 3` `f32` normals (x, y, z of a pixel together), `width`
//! `u32` steps, `width` `u32` material ids, `width` `u8` outcome codes (41 bytes a pixel); then
//! the 32-byte BLAKE3 checksum of every byte before it. A file of any other length is refused
//! as truncated, one whose checksum does not match as damaged (checked as the rows stream, after
//! the last: the merged image is written atomically, so a damaged part leaves none). A part of
//! another format version (version 1, `SDFMPRT1`, had no normals; version 2, `SDFMPRT2`, no
//! checksum) is refused, naming its version: shards are rendered again, not converted.

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::codec::FrameMeta;
use super::encode::{PngCompression, write_streamed};
use super::stream::BandSink;
use super::target::{OutputError, write_atomic};
use super::{Frame, Outcome};

/// The magic bytes at the start of a partial frame file (format version 3).
pub const PART_MAGIC: &[u8; 8] = b"SDFMPRT3";

/// Bytes of the checksum at the end of a partial frame file (BLAKE3 of everything before it).
pub const PART_CHECKSUM_BYTES: u64 = 32;

/// The magic's first seven bytes, common to every format version (the eighth is the version).
const PART_MAGIC_STEM: &[u8; 7] = b"SDFMPRT";

/// Bytes a pixel takes in a partial frame file: RGBA 16, depth 4, normal 12, steps 4,
/// material 4, outcome 1.
pub const PART_PIXEL_BYTES: u64 = 41;

/// Largest header accepted (a tile list of a 65535² image at 16-pixel tiles fits).
const MAX_HEADER_BYTES: u32 = 1 << 28;

/// Errors of partial frame files and their merge.
#[derive(Debug, thiserror::Error)]
pub enum PartError {
    /// Reading or writing a file failed.
    #[error("{path}: {message}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The file is not a partial frame file, or is damaged or truncated.
    #[error("{path}: not a partial frame file of sdfmarch: {what}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Shards of the render are not among the parts.
    #[error(
        "shard{} {} of {of} missing: the parts given hold shards {}",
        if missing.len() == 1 { "" } else { "s" },
        list(missing), list(present)
    )]
    Missing {
        /// The shards missing (1-based).
        missing: Vec<u32>,
        /// The shards given.
        present: Vec<u32>,
        /// The number of shards of the render.
        of: u32,
    },
    /// Two parts are the same shard.
    #[error("shard {shard}/{of} given twice: {first} and {second}")]
    Duplicate {
        /// The shard.
        shard: u32,
        /// Shards of the render.
        of: u32,
        /// The first file.
        first: PathBuf,
        /// The second file.
        second: PathBuf,
    },
    /// A part is of another render than the first part.
    #[error(
        "{path} is not a shard of the same render as {reference}: {field} is {found} there but \
         {expected} in {reference}"
    )]
    Mismatch {
        /// The part that differs.
        path: PathBuf,
        /// The part it was compared with (the first given).
        reference: PathBuf,
        /// What differs.
        field: &'static str,
        /// The reference's value.
        expected: String,
        /// This part's value.
        found: String,
    },
    /// No parts were given.
    #[error("no partial frame files given")]
    Empty,
    /// Writing the merged image failed.
    #[error(transparent)]
    Output(#[from] OutputError),
}

/// Result of partial frame files.
pub type Result<T, E = PartError> = std::result::Result<T, E>;

fn list(v: &[u32]) -> String {
    let s: Vec<String> = v.iter().map(u32::to_string).collect();
    if s.is_empty() {
        "none".into()
    } else {
        s.join(", ")
    }
}

/// What a partial frame file holds and is a render of.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartHeader {
    /// This shard, 1-based.
    pub shard: u32,
    /// Shards of the render.
    pub shards: u32,
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The rows held, `[first, end)`.
    pub rows: [u32; 2],
    /// Tile size of the shard grid (Vulkan: the render's tile; CPU: its bands).
    pub tile: [u32; 2],
    /// The tiles of the shard, `[x, y, w, h]` each, row-major.
    pub tiles: Vec<[u32; 4]>,
    /// The scene's exposure (the PNG tone map of the merged image).
    pub exposure: f32,
    /// What the shard is a render of: scene hash, backend, precision, settings, device, driver.
    pub meta: FrameMeta,
}

/// The rows of shard `shard` (1-based) of `shards`, for an image `height` rows tall cut into
/// tile rows `tile_h` tall: a contiguous run of whole tile rows; `None` when `shard` is not in
/// `1..=shards` or there are fewer tile rows than shards.
pub fn shard_rows(height: u32, tile_h: u32, shard: u32, shards: u32) -> Option<Range<u32>> {
    let tile_rows = u64::from(height.div_ceil(tile_h.max(1)));
    if shard == 0 || shard > shards || u64::from(shards) > tile_rows {
        return None;
    }
    let cut = |i: u32| -> u32 {
        let t = u64::from(i) * tile_rows / u64::from(shards);
        (t * u64::from(tile_h)).min(u64::from(height)) as u32
    };
    Some(cut(shard - 1)..cut(shard))
}

/// The tiles `[x, y, w, h]` covering `rows` of an image `width` wide, in `tile`-sized tiles.
pub fn shard_tiles(width: u32, rows: Range<u32>, tile: [u32; 2]) -> Vec<[u32; 4]> {
    let [tw, th] = [tile[0].max(1), tile[1].max(1)];
    let mut tiles = Vec::new();
    let mut y = rows.start;
    while y < rows.end {
        let h = th.min(rows.end - y);
        let mut x = 0;
        while x < width {
            tiles.push([x, y, tw.min(width - x), h]);
            x += tw;
        }
        y += h;
    }
    tiles
}

fn io_err(path: &Path) -> impl Fn(std::io::Error) -> PartError + '_ {
    move |e| PartError::Io {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// A writer that hashes what it writes (the partial frame file's checksum).
struct Hashed<W: Write> {
    inner: W,
    hasher: blake3::Hasher,
}

impl<W: Write> Write for Hashed<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hasher.update(&buf[..n]);
        Ok(n)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Rows into a partial frame file, checked against its header.
struct PartRows<W: Write> {
    out: W,
    next: u32,
    end: u32,
    width: u32,
    buf: Vec<u8>,
}

impl<W: Write> BandSink for PartRows<W> {
    fn band(&mut self, y: u32, band: &Frame) -> super::target::Result<()> {
        if y != self.next || band.width != self.width || y + band.height > self.end {
            return Err(OutputError::Stream(format!(
                "rows {y}..{} do not follow row {} of the shard's rows ..{}",
                y + band.height,
                self.next,
                self.end
            )));
        }
        if !band.has_surface() {
            return Err(OutputError::NoSurface("a partial frame file".into()));
        }
        let w = band.width as usize;
        for r in 0..band.height as usize {
            let px = r * w..(r + 1) * w;
            self.buf.clear();
            for c in &band.color[px.clone()] {
                c.iter()
                    .for_each(|v| self.buf.extend_from_slice(&v.to_le_bytes()));
            }
            for v in &band.depth[px.clone()] {
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            for n in &band.normal[px.clone()] {
                n.iter()
                    .for_each(|v| self.buf.extend_from_slice(&v.to_le_bytes()));
            }
            for v in &band.steps[px.clone()] {
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            for v in &band.material[px.clone()] {
                self.buf.extend_from_slice(&v.to_le_bytes());
            }
            self.buf.extend(band.outcome[px].iter().map(|&o| o as u8));
            self.out
                .write_all(&self.buf)
                .map_err(|e| OutputError::Stream(e.to_string()))?;
        }
        self.next += band.height;
        Ok(())
    }
}

/// Writes the partial frame file `path` of `header` from the rows `produce` gives the sink it
/// is handed (the header's rows, top to bottom, each once), atomically: when `produce` fails or
/// gives other rows, nothing is left at `path` and its error is returned.
pub fn write_part<T, E: From<OutputError>>(
    path: &Path,
    header: &PartHeader,
    produce: impl FnOnce(&mut dyn BandSink) -> std::result::Result<T, E>,
) -> std::result::Result<T, E> {
    let json = serde_json::to_vec(header).map_err(|e| OutputError::Stream(e.to_string()))?;
    let mut produce = Some(produce);
    let mut produced = None;
    let written = write_atomic(path, |tmp| {
        let mut out = Hashed {
            inner: BufWriter::new(File::create(tmp).map_err(|e| e.to_string())?),
            hasher: blake3::Hasher::new(),
        };
        out.write_all(PART_MAGIC)
            .and_then(|()| out.write_all(&(json.len() as u32).to_le_bytes()))
            .and_then(|()| out.write_all(&json))
            .map_err(|e| e.to_string())?;
        let mut rows = PartRows {
            out,
            next: header.rows[0],
            end: header.rows[1],
            width: header.width,
            buf: Vec::new(),
        };
        let r = produce.take().ok_or("written twice")?(&mut rows);
        let ok = r.is_ok();
        produced = Some(r);
        if !ok {
            return Err("the render failed".into());
        }
        if rows.next != rows.end {
            return Err(format!(
                "rows {}..{} were not rendered",
                rows.next, rows.end
            ));
        }
        let sum = rows.out.hasher.finalize();
        let mut file = rows.out.inner;
        file.write_all(sum.as_bytes())
            .and_then(|()| file.flush())
            .map_err(|e| e.to_string())
    });
    match (produced, written) {
        (Some(Err(e)), _) => Err(e),
        (_, Err(e)) => Err(e.into()),
        (Some(Ok(t)), Ok(())) => Ok(t),
        (None, Ok(())) => Err(OutputError::Stream("nothing was rendered".into()).into()),
    }
}

/// An open partial frame file: its header, then its rows on demand.
pub struct PartReader {
    /// The file.
    pub path: PathBuf,
    /// Its header.
    pub header: PartHeader,
    input: BufReader<File>,
    next: u32,
    /// The checksum of what was read so far, checked after the last row.
    hasher: blake3::Hasher,
    verified: bool,
}

impl PartReader {
    /// Opens `path` and reads its header, checking the file's length against it.
    pub fn open(path: &Path) -> Result<PartReader> {
        let bad = |what: String| PartError::Format {
            path: path.to_path_buf(),
            what,
        };
        let file = File::open(path).map_err(io_err(path))?;
        let meta = file.metadata().map_err(io_err(path))?;
        if !meta.is_file() {
            return Err(bad(
                "it is not a file (a folder or a device): give the shard's .sdfpart file".into(),
            ));
        }
        let len = meta.len();
        let mut input = BufReader::new(file);
        let mut head = [0u8; 12];
        input
            .read_exact(&mut head)
            .map_err(|_| bad("shorter than its 12-byte start".into()))?;
        if &head[..7] == PART_MAGIC_STEM && head[7] != PART_MAGIC[7] {
            return Err(bad(format!(
                "it is of format version {} ({:?}), from another sdfmarch; this one reads \
                 version 3 ({:?}): render the shard again",
                char::from(head[7]),
                String::from_utf8_lossy(&head[..8]),
                "SDFMPRT3"
            )));
        }
        if &head[..8] != PART_MAGIC {
            return Err(bad(format!("it does not start with {:?}", "SDFMPRT3")));
        }
        let n = u32::from_le_bytes([head[8], head[9], head[10], head[11]]);
        if n > MAX_HEADER_BYTES || u64::from(n) + 12 > len {
            return Err(bad(format!("a header of {n} bytes in a file of {len}")));
        }
        let mut json = vec![0; n as usize];
        input.read_exact(&mut json).map_err(io_err(path))?;
        let mut hasher = blake3::Hasher::new();
        hasher.update(&head).update(&json);
        let header: PartHeader =
            serde_json::from_slice(&json).map_err(|e| bad(format!("its header: {e}")))?;
        let [y0, y1] = header.rows;
        if header.shard == 0 || header.shard > header.shards || y0 > y1 || y1 > header.height {
            return Err(bad(format!(
                "shard {}/{} of rows {y0}..{y1} of a {}-row image",
                header.shard, header.shards, header.height
            )));
        }
        let body = u64::from(y1 - y0) * u64::from(header.width) * PART_PIXEL_BYTES;
        let want = 12 + u64::from(n) + body + PART_CHECKSUM_BYTES;
        if want != len {
            return Err(bad(format!(
                "{len} bytes where its header says {want} (rows {y0}..{y1} of {} pixels and the \
                 checksum): truncated or damaged",
                header.width
            )));
        }
        Ok(PartReader {
            path: path.to_path_buf(),
            next: y0,
            header,
            input,
            hasher,
            verified: false,
        })
    }

    /// After the last row: the checksum at the end of the file against what was read.
    fn verify(&mut self) -> Result<()> {
        if self.verified {
            return Ok(());
        }
        let mut sum = [0u8; PART_CHECKSUM_BYTES as usize];
        self.input
            .read_exact(&mut sum)
            .map_err(io_err(&self.path))?;
        if sum != *self.hasher.finalize().as_bytes() {
            return Err(PartError::Format {
                path: self.path.clone(),
                what: "its checksum (BLAKE3) does not match its contents: the file is damaged; \
                       render the shard again"
                    .into(),
            });
        }
        self.verified = true;
        Ok(())
    }

    /// The next `n` rows (fewer at the end of the part; `None` after its last row).
    pub fn rows(&mut self, n: u32) -> Result<Option<Frame>> {
        let n = n.min(self.header.rows[1] - self.next);
        if n == 0 {
            self.verify()?;
            return Ok(None);
        }
        let w = self.header.width as usize;
        let mut band = Frame::new(self.header.width, n);
        let mut row = vec![0u8; w * PART_PIXEL_BYTES as usize];
        for r in 0..n as usize {
            self.input
                .read_exact(&mut row)
                .map_err(io_err(&self.path))?;
            self.hasher.update(&row);
            let word = |i: usize| [row[i * 4], row[i * 4 + 1], row[i * 4 + 2], row[i * 4 + 3]];
            for x in 0..w {
                let i = r * w + x;
                for c in 0..4 {
                    band.color[i][c] = f32::from_le_bytes(word(x * 4 + c));
                }
                band.depth[i] = f32::from_le_bytes(word(4 * w + x));
                for c in 0..3 {
                    band.normal[i][c] = f32::from_le_bytes(word(5 * w + x * 3 + c));
                }
                band.steps[i] = u32::from_le_bytes(word(8 * w + x));
                band.material[i] = u32::from_le_bytes(word(9 * w + x));
                let code = row[40 * w + x];
                band.outcome[i] =
                    Outcome::from_code(u32::from(code)).ok_or_else(|| PartError::Format {
                        path: self.path.clone(),
                        what: format!("outcome code {code} at row {}", self.next + r as u32),
                    })?;
            }
        }
        self.next += n;
        if self.next == self.header.rows[1] {
            self.verify()?;
        }
        Ok(Some(band))
    }
}

/// The fields of two headers that must agree for their parts to be shards of one render
/// (the host may differ: shards run on many machines).
fn agreement(h: &PartHeader) -> Vec<(&'static str, String)> {
    let m = &h.meta;
    vec![
        ("the number of shards", h.shards.to_string()),
        ("the image size", format!("{}x{}", h.width, h.height)),
        ("the tile size", format!("{}x{}", h.tile[0], h.tile[1])),
        ("the exposure", h.exposure.to_string()),
        ("the scene hash", m.scene_hash.clone()),
        ("the backend", m.backend.clone()),
        ("the precision", m.precision.clone()),
        ("the kernel", m.kernel.clone()),
        ("the software builtins", m.soft_builtins.clone()),
        (
            "the workgroup",
            format!("{}x{}", m.workgroup[0], m.workgroup[1]),
        ),
        ("the device", m.device.clone()),
        (
            "the driver",
            [&m.driver, &m.driver_info, &m.driver_version]
                .iter()
                .filter(|w| !w.is_empty())
                .map(|w| w.as_str())
                .collect::<Vec<_>>()
                .join(" "),
        ),
        ("the sdfmarch version", m.sdfmarch_version.clone()),
    ]
}

/// Opens the parts and checks that they are the shards of one render, each exactly once;
/// returns them in shard order.
pub fn open_shards(parts: &[PathBuf]) -> Result<Vec<PartReader>> {
    let mut readers = parts
        .iter()
        .map(|p| PartReader::open(p))
        .collect::<Result<Vec<_>>>()?;
    let first = readers.first().ok_or(PartError::Empty)?;
    let reference = agreement(&first.header);
    let reference_path = first.path.clone();
    for r in &readers[1..] {
        for ((field, expected), (_, found)) in reference.iter().zip(agreement(&r.header)) {
            if *expected != found {
                return Err(PartError::Mismatch {
                    path: r.path.clone(),
                    reference: reference_path.clone(),
                    field,
                    expected: expected.clone(),
                    found,
                });
            }
        }
    }
    readers.sort_by_key(|r| r.header.shard);
    for pair in readers.windows(2) {
        if pair[0].header.shard == pair[1].header.shard {
            return Err(PartError::Duplicate {
                shard: pair[0].header.shard,
                of: pair[0].header.shards,
                first: pair[0].path.clone(),
                second: pair[1].path.clone(),
            });
        }
    }
    let of = readers[0].header.shards;
    let present: Vec<u32> = readers.iter().map(|r| r.header.shard).collect();
    let missing: Vec<u32> = (1..=of).filter(|i| !present.contains(i)).collect();
    if !missing.is_empty() {
        return Err(PartError::Missing {
            missing,
            present,
            of,
        });
    }
    for r in &readers {
        let h = &r.header;
        let want = shard_rows(h.height, h.tile[1], h.shard, h.shards);
        if want != Some(h.rows[0]..h.rows[1]) {
            return Err(PartError::Format {
                path: r.path.clone(),
                what: format!(
                    "shard {}/{} holds rows {}..{}, not the rows that shard renders ({want:?})",
                    h.shard, h.shards, h.rows[0], h.rows[1]
                ),
            });
        }
    }
    Ok(readers)
}

/// Merges the shards `parts` (any order) into the image `out` (PNG or EXR by its extension,
/// written atomically; a PNG compressed as `png` says), streaming their rows; returns the
/// header of the first shard.
pub fn merge(parts: &[PathBuf], out: &Path, png: PngCompression) -> Result<PartHeader> {
    let mut readers = open_shards(parts)?;
    let h = readers[0].header.clone();
    write_streamed(out, (h.width, h.height), (h.exposure, png), |sink| {
        for r in &mut readers {
            let mut y = r.header.rows[0];
            while let Some(band) = r.rows(64)? {
                sink.band(y, &band)?;
                y += band.height;
            }
        }
        Ok::<(), PartError>(())
    })?;
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_cover_the_tile_rows_once_in_order() {
        for (h, th, n) in [(100, 16, 3), (7, 1, 7), (256, 256, 1), (1000, 64, 16)] {
            let mut next = 0;
            for i in 1..=n {
                let r = shard_rows(h, th, i, n).unwrap();
                assert_eq!(r.start, next, "shard {i}/{n} of {h} rows in tiles of {th}");
                assert!(r.start % th == 0 && r.end > r.start);
                next = r.end;
            }
            assert_eq!(next, h);
        }
        assert_eq!(shard_rows(100, 64, 1, 3), None, "2 tile rows, 3 shards");
        assert_eq!(shard_rows(100, 16, 0, 3), None);
        assert_eq!(shard_rows(100, 16, 4, 3), None);
        let tiles = shard_tiles(10, 16..20, [4, 3]);
        assert_eq!(
            tiles,
            vec![
                [0, 16, 4, 3],
                [4, 16, 4, 3],
                [8, 16, 2, 3],
                [0, 19, 4, 1],
                [4, 19, 4, 1],
                [8, 19, 2, 1]
            ]
        );
    }
}
