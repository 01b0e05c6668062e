//! FNV-1a, 64 bits: the fast hash of in-memory maps that compare what they find (the kernel
//! map hashes the SPIR-V and the scene data's chunk lengths, then compares the SPIR-V and the
//! data of what it finds) and of human-sized identifiers (the scene
//! hash in tuning keys and reports). Stable across runs and platforms. Keys that must tie a
//! stored artefact to its content are SHA-256 ([`crate::files::sealed::key`]).

/// A running FNV-1a 64 hash.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fnv1a(u64);

impl Default for Fnv1a {
    fn default() -> Self {
        Fnv1a::new()
    }
}

impl Fnv1a {
    /// The hash of nothing (the FNV offset basis).
    pub const fn new() -> Fnv1a {
        Fnv1a(0xcbf2_9ce4_8422_2325)
    }

    /// Continues from an earlier hash value.
    pub const fn resume(hash: u64) -> Fnv1a {
        Fnv1a(hash)
    }

    /// Feeds bytes.
    pub fn write(&mut self, bytes: &[u8]) -> &mut Fnv1a {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
        self
    }

    /// The hash so far.
    pub const fn finish(&self) -> u64 {
        self.0
    }
}

/// The hash of `bytes`.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    Fnv1a::new().write(bytes).finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
        let mut h = Fnv1a::new();
        h.write(b"fo");
        assert_eq!(
            Fnv1a::resume(h.finish()).write(b"o").finish(),
            fnv1a(b"foo")
        );
    }
}
