//! The crate's one random number generator: SplitMix64, small, fast and seedable (test data and
//! generated scenes need no dependency). Each user keeps its own sequences by its salt: the
//! scene-test generator ([`Rng::new`]) and the oracle's grammar generator
//! (`oracle::generate::rng`) draw different scenes from the same seed.

use glam::DVec3;

/// The salt of [`Rng::new`] (the golden ratio's bits, SplitMix64's own increment).
pub const DEFAULT_SALT: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64.
#[derive(Debug, Clone)]
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed, with [`DEFAULT_SALT`].
    pub fn new(seed: u64) -> Rng {
        Rng::with_salt(seed, DEFAULT_SALT)
    }
    /// A generator from a seed and a salt: another salt, another sequence for each seed.
    pub fn with_salt(seed: u64, salt: u64) -> Rng {
        Rng(seed ^ salt)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform integer in [0, n) (0 for n = 0).
    pub fn below(&mut self, n: u32) -> u32 {
        (self.next_u64() % u64::from(n.max(1))) as u32
    }
    /// Uniform integer in [lo, hi].
    pub fn int(&mut self, lo: u32, hi: u32) -> u32 {
        lo + (self.next_u64() % u64::from(hi - lo + 1)) as u32
    }
    /// True with probability p.
    pub fn chance(&mut self, p: f64) -> bool {
        self.unit() < p
    }
    /// A vector with components in [lo, hi).
    pub fn vec(&mut self, lo: f64, hi: f64) -> DVec3 {
        DVec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
    /// A random unit vector (rejection sampling in the unit ball, away from its centre).
    pub fn unit_vec(&mut self) -> DVec3 {
        loop {
            let v = self.vec(-1.0, 1.0);
            let l = v.length();
            if l > 0.1 && l <= 1.0 {
                return v / l;
            }
        }
    }
    /// One of the items.
    pub fn pick<T: Copy>(&mut self, items: &[T]) -> T {
        items[self.int(0, items.len() as u32 - 1) as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sequences the shipped seeds were found with (tests/oracle-regressions names seeds of
    /// the oracle's generator; the scene tests name seeds of the default salt): pinned.
    #[test]
    fn the_sequences_of_both_salts_are_kept() {
        // Computed from the two generators this one replaced (same seed, their salts).
        assert_eq!(Rng::new(1).next_u64(), 0xe99f_f867_dbf6_82c9);
        assert_eq!(
            Rng::with_salt(1, 0x6A09_E667_F3BC_C909).next_u64(),
            0x1ac0_46dd_a8e8_6e2a
        );
        let mut d = Rng::new(5);
        assert!((0..1000).all(|_| d.below(3) < 3 && (2..=4).contains(&d.int(2, 4))));
    }
}
