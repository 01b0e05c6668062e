//! Sealed files: a cached artefact stored with the key it was stored under and a checksum of its
//! bytes, so a file that was cut, altered or copied from another key is found out on load.
//!
//! Layout (84-byte header, little-endian): `SDFMSEAL`, format version (u32), the key (32
//! bytes), the payload's length (u64), the payload's BLAKE3 checksum (32 bytes), then the
//! payload.
//!
//! Keys are SHA-256 ([`key`], [`key_of`]); the checksum is BLAKE3 (format version 2; version 1
//! used SHA-256), which checks a 4.2 MB kernel entry of 16384 spheres in 0.6–0.8 ms where
//! SHA-256, with the CPU's SHA instructions, took 2.6 ms: the check is on every warm render's
//! path to its pipeline, the keys' inputs are small.
//!
//! ```
//! use sdfmarch::files::sealed::{self, Loaded};
//!
//! let dir = tempfile::tempdir().unwrap();
//! let path = dir.path().join("entry.bin");
//! let key = sealed::key(&[b"kernel", b"source text"]);
//! sealed::write(&path, &key, b"artefact").unwrap();
//! assert!(matches!(sealed::read(&path, &key, 1 << 20), Loaded::Valid(b) if b == b"artefact"));
//! let other = sealed::key(&[b"kernel", b"another source"]);
//! assert!(matches!(sealed::read(&path, &other, 1 << 20), Loaded::Damaged(_)));
//! ```

use std::path::Path;

use sha2::{Digest, Sha256};

use super::{FileError, Result};

/// A SHA-256 digest: a cache key.
pub type Key = [u8; 32];

/// The first bytes of a sealed file.
pub const MAGIC: &[u8; 8] = b"SDFMSEAL";

/// The format version this build writes and reads (2: the payload's checksum is BLAKE3; 1 had
/// SHA-256, and its files are refused as [`SealError::Version`]).
pub const VERSION: u32 = 2;

/// Bytes before the payload.
pub const HEADER_BYTES: usize = 8 + 4 + 32 + 8 + 32;

/// The SHA-256 of `parts`, each prefixed with its length (so `["ab", "c"]` and `["a", "bc"]`
/// differ): a cache key over everything that determines an artefact.
pub fn key(parts: &[&[u8]]) -> Key {
    let mut h = Sha256::new();
    for p in parts {
        h.update((p.len() as u64).to_le_bytes());
        h.update(p);
    }
    h.finalize().into()
}

/// The SHA-256 of `label` (length-prefixed, as in [`key`]) followed by `value` in postcard's
/// binary form, written straight into the hash: exact bits for every float (NaN and infinities
/// included, which a text form may merge), a length before every list, an index for every enum
/// variant, so two different values of one type never write the same bytes. `None` when the
/// value cannot be serialised.
pub fn key_of<T: serde::Serialize>(label: &[u8], value: &T) -> Option<Key> {
    let mut h = Sha256::new();
    h.update((label.len() as u64).to_le_bytes());
    h.update(label);
    // postcard writes a field at a time (a float is 4 bytes): gathered into 16 KiB before the
    // hash sees them, the same bytes in the same order, so the keys are unchanged.
    let mut buffered = std::io::BufWriter::with_capacity(16 << 10, &mut h);
    postcard::to_io(value, &mut buffered).ok()?;
    buffered.into_inner().ok()?;
    Some(h.finalize().into())
}

/// Lower-case hexadecimal of bytes (a key as a file name).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The checksum a sealed file holds of its payload.
fn checksum(payload: &[u8]) -> blake3::Hash {
    blake3::hash(payload)
}

/// `payload` sealed under `key`.
pub fn seal(key: &Key, payload: &[u8]) -> Vec<u8> {
    let mut out = Vec::with_capacity(HEADER_BYTES + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&VERSION.to_le_bytes());
    out.extend_from_slice(key);
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(checksum(payload).as_bytes());
    out.extend_from_slice(payload);
    out
}

/// Why a sealed file's contents cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SealError {
    /// No sealed-file header (another format, or cut before the header's end).
    #[error("it is not a sealed sdfmarch cache file ({0} bytes, no complete header)")]
    NotSealed(usize),
    /// Written by another format version.
    #[error("it has format version {0}, this sdfmarch reads version {VERSION}")]
    Version(u32),
    /// Stored under another key: another artefact's file.
    #[error("it holds the artefact of another key ({0})")]
    OtherKey(String),
    /// Shorter or longer than its header says.
    #[error("it holds {found} payload bytes, its header says {expected}")]
    Length {
        /// From the header.
        expected: u64,
        /// In the file.
        found: u64,
    },
    /// The payload's checksum differs.
    #[error("its checksum does not match its contents")]
    Checksum,
}

/// The payload of a sealed file, verified against `key`.
pub fn unseal<'a>(bytes: &'a [u8], key: &Key) -> std::result::Result<&'a [u8], SealError> {
    if bytes.len() < HEADER_BYTES || &bytes[..8] != MAGIC {
        return Err(SealError::NotSealed(bytes.len()));
    }
    let version = u32::from_le_bytes(bytes[8..12].try_into().expect("4 bytes"));
    if version != VERSION {
        return Err(SealError::Version(version));
    }
    if &bytes[12..44] != key {
        return Err(SealError::OtherKey(hex(&bytes[12..20])));
    }
    let expected = u64::from_le_bytes(bytes[44..52].try_into().expect("8 bytes"));
    let payload = &bytes[HEADER_BYTES..];
    if payload.len() as u64 != expected {
        return Err(SealError::Length {
            expected,
            found: payload.len() as u64,
        });
    }
    if checksum(payload).as_bytes() != &bytes[52..84] {
        return Err(SealError::Checksum);
    }
    Ok(payload)
}

/// What reading a sealed file found.
#[derive(Debug)]
pub enum Loaded {
    /// No file.
    Missing,
    /// The verified payload.
    Valid(Vec<u8>),
    /// A file whose contents fail the checks: delete it and store the artefact anew.
    Damaged(SealError),
    /// A path that cannot be read as a cache file (a folder, a FIFO, no permission, too large).
    Unusable(FileError),
}

/// Reads the sealed file `path` stored under `key`, of at most `limit` payload bytes.
pub fn read(path: &Path, key: &Key, limit: u64) -> Loaded {
    match super::read_regular(path, limit.saturating_add(HEADER_BYTES as u64)) {
        Ok(mut bytes) => match unseal(&bytes, key) {
            Ok(_) => {
                // The payload moved to the front in place: no second buffer of its size.
                bytes.drain(..HEADER_BYTES);
                Loaded::Valid(bytes)
            }
            Err(e) => Loaded::Damaged(e),
        },
        Err(FileError::Io { cause, .. }) if cause.kind() == std::io::ErrorKind::NotFound => {
            Loaded::Missing
        }
        Err(e) => Loaded::Unusable(e),
    }
}

/// Writes `payload` sealed under `key` to `path`, atomically ([`super::write_bytes`]).
pub fn write(path: &Path, key: &Key, payload: &[u8]) -> Result<()> {
    super::write_bytes(path, &seal(key, payload))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_value_s_key_is_the_hash_of_its_label_and_its_whole_binary_form() {
        // Larger than the buffer before the hash, so it is flushed more than once: the key is
        // the SHA-256 of the label's length and bytes and of postcard's bytes, in one piece.
        let value: Vec<(f32, u64, String)> = (0..5000)
            .map(|i| (i as f32 * 0.5, i * 7, format!("n{i}")))
            .collect();
        let mut bytes = Vec::new();
        postcard::to_io(&value, &mut bytes).unwrap();
        assert!(bytes.len() > 3 * (16 << 10), "{} bytes", bytes.len());
        let mut h = Sha256::new();
        h.update(5u64.to_le_bytes());
        h.update(b"label");
        h.update(&bytes);
        let whole: Key = h.finalize().into();
        assert_eq!(key_of(b"label", &value), Some(whole));
        assert_ne!(key_of(b"label", &&value[1..]), Some(whole));
    }

    #[test]
    fn every_damage_is_found() {
        let k = key(&[b"a"]);
        let sealed = seal(&k, b"0123456789");
        assert_eq!(unseal(&sealed, &k).unwrap(), b"0123456789");
        // Cut anywhere.
        for n in 0..sealed.len() {
            assert!(unseal(&sealed[..n], &k).is_err(), "cut at {n}");
        }
        // Any byte changed.
        for i in 0..sealed.len() {
            let mut bad = sealed.clone();
            bad[i] ^= 0x40;
            assert!(unseal(&bad, &k).is_err(), "byte {i} changed");
        }
        // Another key's file.
        assert!(matches!(
            unseal(&seal(&key(&[b"b"]), b"0123456789"), &k),
            Err(SealError::OtherKey(_))
        ));
        assert_ne!(key(&[b"ab", b"c"]), key(&[b"a", b"bc"]));
    }

    #[test]
    fn a_file_of_format_version_1_is_refused_as_of_another_version() {
        let k = key(&[b"a"]);
        // Version 1's layout: the same header with the payload's SHA-256 as its checksum.
        let mut old = seal(&k, b"0123456789");
        old[8..12].copy_from_slice(&1u32.to_le_bytes());
        old[52..84].copy_from_slice(&Sha256::digest(b"0123456789"));
        assert_eq!(unseal(&old, &k), Err(SealError::Version(1)));
        // The checksum is BLAKE3's: a SHA-256 in its place under this version is damage.
        old[8..12].copy_from_slice(&VERSION.to_le_bytes());
        assert_eq!(unseal(&old, &k), Err(SealError::Checksum));
    }
}
