//! Standard normals for the noise field, batched: bit for bit the numbers of
//! `Pcg64Mcg::seed_from_u64(seed)` sampled with `rand_distr::StandardNormal` (the noise
//! stream of every dataset, fit and fixture so far), somewhat faster: 1.06–1.18× for the
//! field alone (`degrade/normals_230` against `degrade/normals_230_ndarray_rand` in the same
//! run, 128–147 µs against 152–158 µs per 230×230 field, three runs on the shared 2-core VM at
//! load ≈ 1), and no array allocated per call.
//!
//! # Why not `rng.sample(StandardNormal)` (or `ndarray-rand`) per pixel
//!
//! `StandardNormal` is a ziggurat (ZIGNOR, Doornik 2005) over `next_u64()`: one 64-bit word
//! per draw on the fast path (≈ 98.8 % of draws), more on the rare wedge and tail paths.
//! Drawn one at a time from `Pcg64Mcg`, each word waits for the previous state's 128-bit
//! multiply (a dependency chain of ~5 cycles), and the branchy sampler sits in the same loop.
//! `ndarray-rand`'s `Array::random_using(shape, StandardNormal, rng)` is that same loop (and
//! allocates a new array per call); `bench-suite/benches/degrade.rs` measures both side by side.
//!
//! Here the generator is the same MCG (`state ← state · M`, output XSL-RR) stepped in four
//! interleaved lanes (`state·M, state·M², state·M³, state·M⁴`, each advanced by `M⁴`), which
//! gives the identical word sequence without the dependency chain, into a block of words;
//! the ziggurat then runs over the block with its fast path inlined and the wedge and tail
//! paths out of line, taking further words from the same block in order. The output is
//! identical to `rand_distr` 0.5's `StandardNormal` for `f32` (an `f64` draw rounded to
//! `f32`) over `rand_pcg` 0.9's `Pcg64Mcg`, seeded by `rand_core` 0.9's `seed_from_u64`
//! (tests check it against those crates for many seeds and lengths).

use crate::ziggurat_tables::{ZIG_NORM_F, ZIG_NORM_R, ZIG_NORM_X};
use ndarray::ArrayViewMut2;
use rand::SeedableRng;

/// `rand_pcg`'s `Mcg128Xsl64` multiplier.
const MULTIPLIER: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;
const M2: u128 = MULTIPLIER.wrapping_mul(MULTIPLIER);
const M3: u128 = M2.wrapping_mul(MULTIPLIER);
const M4: u128 = M2.wrapping_mul(M2);

/// Words per block (4 KiB, in L1).
const BLOCK: usize = NormalStream::BLOCK_WORDS;

/// The state of `Pcg64Mcg` as `seed_from_u64` makes it: `rand_core`'s default
/// `seed_from_u64` (a PCG32 filling the 16 seed bytes) applied to a seed type whose
/// `from_seed` is `Mcg128Xsl64`'s (`u128::from_le_bytes(seed) | 1`).
struct McgSeed(u128);

impl SeedableRng for McgSeed {
    type Seed = [u8; 16];
    fn from_seed(seed: Self::Seed) -> Self {
        McgSeed(u128::from_le_bytes(seed) | 1)
    }
}

#[inline(always)]
fn output_xsl_rr(state: u128) -> u64 {
    let rot = (state >> 122) as u32;
    let xsl = ((state >> 64) as u64) ^ (state as u64);
    xsl.rotate_right(rot)
}

/// A seeded stream of 64-bit words identical to `Pcg64Mcg::seed_from_u64(seed).next_u64()`,
/// produced a block at a time, and standard normals drawn from it.
pub struct NormalStream {
    /// Lane states: the states of the next four words.
    lanes: [u128; 4],
    block: [u64; BLOCK],
    /// Next unread word of `block`.
    pos: usize,
}

impl std::fmt::Debug for NormalStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NormalStream { .. }")
    }
}

impl NormalStream {
    /// Words generated per block (4 KiB, in L1); a draw that needs more words than its
    /// block has left continues in the next block.
    pub const BLOCK_WORDS: usize = 512;

    /// The stream of `Pcg64Mcg::seed_from_u64(seed)`.
    pub fn new(seed: u64) -> Self {
        let s = McgSeed::seed_from_u64(seed).0;
        NormalStream {
            lanes: [
                s.wrapping_mul(MULTIPLIER),
                s.wrapping_mul(M2),
                s.wrapping_mul(M3),
                s.wrapping_mul(M4),
            ],
            block: [0; BLOCK],
            pos: BLOCK,
        }
    }

    fn refill(&mut self) {
        let [mut a, mut b, mut c, mut d] = self.lanes;
        for w in self.block.chunks_exact_mut(4) {
            w[0] = output_xsl_rr(a);
            w[1] = output_xsl_rr(b);
            w[2] = output_xsl_rr(c);
            w[3] = output_xsl_rr(d);
            a = a.wrapping_mul(M4);
            b = b.wrapping_mul(M4);
            c = c.wrapping_mul(M4);
            d = d.wrapping_mul(M4);
        }
        self.lanes = [a, b, c, d];
        self.pos = 0;
    }

    /// The next word (`Pcg64Mcg::next_u64`).
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        if self.pos == BLOCK {
            self.refill();
        }
        let w = self.block[self.pos];
        self.pos += 1;
        w
    }

    /// `rand`'s `StandardUniform` for `f64`: 53 bits, `[0, 1)`.
    fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// `rand`'s `Open01` for `f64`: 52 bits, `(0, 1)`.
    fn open01(&mut self) -> f64 {
        let fraction = self.next_u64() >> 12;
        f64::from_bits(fraction | (1023u64 << 52)) - (1.0 - f64::EPSILON / 2.0)
    }

    /// The ziggurat's first step from word `bits`: strip `i`, `u ∈ [−1, 1)`, `x = u·x_i`.
    #[inline(always)]
    fn candidate(bits: u64) -> (usize, f64, f64) {
        let i = bits as usize & 0xff;
        let u = f64::from_bits((bits >> 12) | (1024u64 << 52)) - 3.0;
        (i, u, u * ZIG_NORM_X[i])
    }

    /// The rest of a draw whose first candidate (strip `i`, `u`, `x`) was rejected by the
    /// fast test: the tail (strip 0) or the wedge test, then new candidates until one is
    /// accepted (`rand_distr`'s loop, word for word).
    #[cold]
    #[inline(never)]
    fn slow(&mut self, mut i: usize, mut u: f64, mut x: f64) -> f64 {
        loop {
            if i == 0 {
                return self.tail(u);
            }
            if ZIG_NORM_F[i + 1] + (ZIG_NORM_F[i] - ZIG_NORM_F[i + 1]) * self.uniform()
                < (-x * x / 2.0).exp()
            {
                return x;
            }
            (i, u, x) = Self::candidate(self.next_u64());
            if x.abs() < ZIG_NORM_X[i + 1] {
                return x;
            }
        }
    }

    /// Marsaglia's tail beyond `R`, on the side of `u`'s sign.
    fn tail(&mut self, u: f64) -> f64 {
        let (mut x, mut y) = (1.0f64, 0.0f64);
        while -2.0 * y < x * x {
            let x_ = self.open01();
            let y_ = self.open01();
            x = x_.ln() / ZIG_NORM_R;
            y = y_.ln();
        }
        if u < 0.0 {
            x - ZIG_NORM_R
        } else {
            ZIG_NORM_R - x
        }
    }

    /// One standard normal (`rng.sample::<f64, _>(StandardNormal)`).
    #[inline]
    pub fn normal_f64(&mut self) -> f64 {
        let (i, u, x) = Self::candidate(self.next_u64());
        if x.abs() < ZIG_NORM_X[i + 1] {
            x
        } else {
            self.slow(i, u, x)
        }
    }

    /// Fill `out` with standard normals (`rng.sample::<f32, _>(StandardNormal)` each).
    pub fn fill_f32(&mut self, out: &mut [f32]) {
        let mut k = 0;
        while k < out.len() {
            if self.pos == BLOCK {
                self.refill();
            }
            // The fast path over as many words as the block holds and `out` needs (one word
            // per output while no draw is rejected); a rejected draw leaves the loop and is
            // finished out of line from the following words of the same block.
            let n = (BLOCK - self.pos).min(out.len() - k);
            let words = &self.block[self.pos..self.pos + n];
            let dst = &mut out[k..k + n];
            let mut rejected = None;
            for (t, (&w, d)) in words.iter().zip(dst.iter_mut()).enumerate() {
                let (i, u, x) = Self::candidate(w);
                if x.abs() < ZIG_NORM_X[i + 1] {
                    *d = x as f32;
                } else {
                    rejected = Some((t, i, u, x));
                    break;
                }
            }
            match rejected {
                None => {
                    self.pos += n;
                    k += n;
                }
                Some((t, i, u, x)) => {
                    self.pos += t + 1;
                    out[k + t] = self.slow(i, u, x) as f32;
                    k += t + 1;
                }
            }
        }
    }
}

/// Fill `out` with standard normals for `seed`: `Pcg64Mcg::seed_from_u64(seed)`, one
/// `rand_distr::StandardNormal` draw per pixel in row-major order (bit for bit; drawn by a
/// [`NormalStream`]).
pub fn fill_standard_normals(mut out: ArrayViewMut2<'_, f32>, seed: u64) {
    let mut stream = NormalStream::new(seed);
    match out.as_slice_mut() {
        Some(s) => stream.fill_f32(s),
        None => {
            for mut row in out.rows_mut() {
                match row.as_slice_mut() {
                    Some(s) => stream.fill_f32(s),
                    None => row.iter_mut().for_each(|v| *v = stream.normal_f64() as f32),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, RngCore};
    use rand_distr::StandardNormal;
    use rand_pcg::Pcg64Mcg;

    #[test]
    fn words_are_pcg64mcg() {
        for seed in [0u64, 1, 2, 7, 42, u64::MAX, 0x9E37_79B9_7F4A_7C15] {
            let mut ours = NormalStream::new(seed);
            let mut theirs = Pcg64Mcg::seed_from_u64(seed);
            for k in 0..3 * BLOCK + 5 {
                assert_eq!(ours.next_u64(), theirs.next_u64(), "seed {seed}, word {k}");
            }
        }
    }

    #[test]
    fn normals_are_rand_distr_standard_normal() {
        // Lengths around the block size, and an image's worth (thousands of wedge and
        // dozens of tail draws).
        for (seed, len) in [
            (0u64, 1usize),
            (1, 511),
            (2, 512),
            (3, 513),
            (4, 1537),
            (5, 52_900),
        ] {
            let mut ours = vec![0.0f32; len];
            NormalStream::new(seed).fill_f32(&mut ours);
            let mut rng = Pcg64Mcg::seed_from_u64(seed);
            for (k, v) in ours.iter().enumerate() {
                let want: f32 = rng.sample(StandardNormal);
                assert_eq!(v.to_bits(), want.to_bits(), "seed {seed}, draw {k}");
            }
        }
        let mut s = NormalStream::new(9);
        let mut rng = Pcg64Mcg::seed_from_u64(9);
        for k in 0..20_000 {
            let want: f64 = rng.sample(StandardNormal);
            assert_eq!(s.normal_f64().to_bits(), want.to_bits(), "draw {k}");
        }
    }

    #[test]
    fn split_fills_continue_the_stream() {
        let mut whole = vec![0.0f32; 3000];
        NormalStream::new(11).fill_f32(&mut whole);
        let mut parts = vec![0.0f32; 3000];
        let mut s = NormalStream::new(11);
        let (a, rest) = parts.split_at_mut(700);
        s.fill_f32(a);
        let (b, c) = rest.split_at_mut(1);
        s.fill_f32(b);
        s.fill_f32(c);
        assert_eq!(whole, parts);
    }
}
