//! The seed's tone map, `1 - exp(-exposure · c)`: the function ([`tone_map`], [`tone_map_u8`])
//! and, for images, the same 8-bit values by table ([`ToneMapU8`]).
//!
//! An 8-bit image of 1024×768 pixels tone-maps 2.4 million channels, and `exp` takes ~7 ns a
//! call there (~17 ms of one core, on the cores lavapipe renders with). [`tone_map_u8`] is
//! monotonic in `c`, so it is fixed by the 255 least inputs at which it reaches 1, 2, … 255;
//! [`ToneMapU8`] finds them once per exposure and then reads a channel's byte from the bits of
//! its `f32` — a table lookup and a comparison or two, with no `exp`.

/// The seed's tone map of a linear value: `1 - exp(-exposure · c)`, in [0, 1).
pub fn tone_map(c: f32, exposure: f32) -> f32 {
    if c.is_finite() {
        1.0 - (-exposure * c.max(0.0)).exp()
    } else {
        0.0
    }
}

/// The 8-bit value an image stores for a linear channel: [`tone_map`] scaled to 255 and rounded.
pub fn tone_map_u8(c: f32, exposure: f32) -> u8 {
    (tone_map(c, exposure) * 255.0 + 0.5).clamp(0.0, 255.0) as u8
}

/// Bits of an `f32` below a bucket of [`ToneMapU8`]'s table: 7 mantissa bits are left, so a
/// bucket spans 1/128 of an octave, over which the byte rises by at most 255/(128·e) < 1.
const BUCKET_SHIFT: u32 = 16;

/// The bits of +∞: every bit pattern at or above it is infinite, NaN or negative.
const INFINITY_BITS: u32 = 0x7F80_0000;

/// [`tone_map_u8`] at one exposure, by table: the same byte for every `f32` (NaN, infinities,
/// negatives and subnormals included), without calling `exp`.
///
/// ```
/// use sdfmarch::frame::{ToneMapU8, tone_map_u8};
///
/// let q = ToneMapU8::new(0.8);
/// for c in [0.0, 0.01, 0.5, 1.0, 7.5, f32::NAN, -1.0] {
///     assert_eq!(q.get(c), tone_map_u8(c, 0.8));
/// }
/// ```
#[derive(Debug, Clone)]
pub struct ToneMapU8 {
    exposure: f32,
    table: Option<Table>,
}

/// The least input (as bits of a non-negative `f32`) at which the byte reaches each value, and
/// the byte at the start of every bucket between the first and the last of them.
#[derive(Debug, Clone)]
struct Table {
    /// `at_least[k]`: the least non-negative `c` with `tone_map_u8(c) ≥ k`, for k in 1..=255
    /// (+∞ when no finite `c` reaches it); `at_least[0]` is 0 and `at_least[256]` +∞, so a
    /// byte of 255 never steps past the end.
    at_least: [f32; 257],
    /// The bits at which bucket 0 starts (those of `at_least[1]`, rounded down to a bucket).
    first: u32,
    /// The byte at the start of each bucket.
    base: Vec<u8>,
    /// The byte above the last bucket: the number of finite thresholds (255 unless the
    /// exposure is so small that no finite `c` reaches the top).
    top: u8,
}

impl ToneMapU8 {
    /// The table of `exposure` (~8 000 evaluations of [`tone_map_u8`]); an exposure that is
    /// not finite and positive (which a scene's validation refuses) is evaluated channel by
    /// channel instead.
    pub fn new(exposure: f32) -> ToneMapU8 {
        let table = (exposure.is_finite() && exposure > 0.0).then(|| Table::new(exposure));
        ToneMapU8 { exposure, table }
    }

    /// `tone_map_u8(c, exposure)`.
    #[inline]
    pub fn get(&self, c: f32) -> u8 {
        let Some(t) = &self.table else {
            return tone_map_u8(c, self.exposure);
        };
        let bits = c.to_bits();
        // Negatives (the sign bit), NaN and +∞ map to 0, as `tone_map` says; so do the
        // values below the first threshold.
        if bits >= INFINITY_BITS || bits < t.first {
            return 0;
        }
        let bucket = ((bits - t.first) >> BUCKET_SHIFT) as usize;
        let Some(&base) = t.base.get(bucket) else {
            return t.top;
        };
        // A bucket holds at most one threshold but where rounding crowds them: the first
        // comparison without a branch, the rare others in a loop.
        let mut v = base + u8::from(c >= t.at_least[usize::from(base) + 1]);
        while c >= t.at_least[usize::from(v) + 1] {
            v += 1;
        }
        v
    }
}

impl Table {
    fn new(exposure: f32) -> Table {
        let q = |bits: u32| tone_map_u8(f32::from_bits(bits), exposure);
        let mut at_least = [f32::INFINITY; 257];
        at_least[0] = 0.0;
        let mut low = 0u32;
        for (k, slot) in at_least.iter_mut().enumerate().take(256).skip(1) {
            // The least bits in low..INFINITY_BITS whose byte is at least k (the thresholds
            // rise with k, so each search starts at the one before).
            let (mut lo, mut hi) = (low, INFINITY_BITS);
            while lo < hi {
                let mid = lo + (hi - lo) / 2;
                if q(mid) >= k as u8 {
                    hi = mid;
                } else {
                    lo = mid + 1;
                }
            }
            if lo < INFINITY_BITS {
                *slot = f32::from_bits(lo);
            }
            low = lo;
        }
        let first = at_least[1].to_bits().min(INFINITY_BITS) >> BUCKET_SHIFT << BUCKET_SHIFT;
        // Buckets up to the one that holds the last finite threshold; above it, `top`.
        let top = at_least[1..256].iter().filter(|t| t.is_finite()).count() as u8;
        let last = at_least[usize::from(top).max(1)]
            .to_bits()
            .min(INFINITY_BITS);
        let buckets = (last.saturating_sub(first) >> BUCKET_SHIFT) as usize + 1;
        // Each bucket's byte: the number of thresholds at or below its start, counted on.
        let mut below = 0u8;
        let base = (0..buckets)
            .map(|b| {
                let start = f32::from_bits(first + ((b as u32) << BUCKET_SHIFT));
                while below < top && at_least[usize::from(below) + 1] <= start {
                    below += 1;
                }
                below
            })
            .collect();
        Table {
            at_least,
            first,
            base,
            top,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The exposures of the tests: the seed's (0.8 in f32), 1, ones that push the thresholds
    /// to the ends of the range, and subnormal ones under which no finite `c` reaches 255
    /// (1e-40: 8 at most) or 1 (1e-45).
    const EXPOSURES: [f32; 8] = [0.8, 1.0, 0.013, 37.0, 1e-30, 3e30, 1e-40, 1e-45];

    fn same_at(q: &ToneMapU8, e: f32, bits: u32) {
        let c = f32::from_bits(bits);
        assert_eq!(
            q.get(c),
            tone_map_u8(c, e),
            "exposure {e}, c = {c:e} (bits {bits:#010x})"
        );
    }

    #[test]
    fn the_table_gives_the_function_s_byte_around_every_threshold_and_across_the_range() {
        for e in EXPOSURES {
            let q = ToneMapU8::new(e);
            let t = q
                .table
                .as_ref()
                .expect("a positive finite exposure has a table");
            same_at(&q, e, f32::MAX.to_bits());
            for th in t.at_least[1..256].iter().filter(|t| t.is_finite()) {
                let b = th.to_bits();
                for bits in b.saturating_sub(300)..=b.saturating_add(300) {
                    same_at(&q, e, bits);
                }
            }
            // Every 4099th bit pattern of all 2^32 (positive, negative, NaN), and the ends.
            for bits in (0..=u32::MAX).step_by(4099) {
                same_at(&q, e, bits);
            }
            for c in [
                0.0,
                -0.0,
                f32::MIN_POSITIVE,
                f32::from_bits(1),
                f32::MAX,
                f32::INFINITY,
                f32::NEG_INFINITY,
                f32::NAN,
                -f32::NAN,
                -1.0,
            ] {
                same_at(&q, e, c.to_bits());
            }
        }
    }

    #[test]
    fn the_thresholds_are_where_the_byte_rises() {
        let e = 0.8;
        let q = ToneMapU8::new(e);
        let t = q.table.as_ref().expect("a table");
        for k in 1..256 {
            let th = t.at_least[k];
            assert!(th.is_finite(), "every byte is reached at exposure {e}");
            assert!(tone_map_u8(th, e) >= k as u8);
            assert!(tone_map_u8(f32::from_bits(th.to_bits() - 1), e) < k as u8);
        }
        assert!(t.base.len() < 4096, "{} buckets", t.base.len());
    }

    #[test]
    fn an_exposure_without_a_table_is_evaluated_directly() {
        for e in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            let q = ToneMapU8::new(e);
            assert!(q.table.is_none());
            for c in [0.0, 0.5, 3.0, f32::NAN] {
                assert_eq!(q.get(c), tone_map_u8(c, e));
            }
        }
    }

    /// Every one of the 2^32 bit patterns, at the seed's exposure and at 1 (~30 s a release
    /// build): `cargo test --release --lib tone -- --ignored`.
    #[test]
    #[ignore = "exhaustive: every f32, run by hand"]
    fn the_table_gives_the_function_s_byte_for_every_f32() {
        for e in [0.8, 1.0] {
            let q = ToneMapU8::new(e);
            let wrong = (0..=u32::MAX)
                .filter(|&b| q.get(f32::from_bits(b)) != tone_map_u8(f32::from_bits(b), e))
                .count();
            assert_eq!(wrong, 0, "exposure {e}");
        }
    }
}
