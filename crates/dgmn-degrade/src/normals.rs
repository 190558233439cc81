//! Standard normals for the noise field: Box–Muller pairs from the words of `Pcg64Mcg`,
//! computed eight at a time.
//!
//! # The stream
//!
//! For seed `s` the words are those of `rand_pcg::Pcg64Mcg::seed_from_u64(s)` (tests compare
//! them with that crate), generated in four interleaved lanes (`state·M, state·M², state·M³,
//! state·M⁴`, each advanced by `M⁴`: the same sequence without the chain of 128-bit
//! multiplies of one state) a block of [`NormalStream::BLOCK_WORDS`] at a time. Every word
//! gives one pair of normals by the Box–Muller transform:
//!
//! * `u₁ = (⌊w / 2³³⌋ + ½) / 2³¹`, from the top 31 bits, in `(0, 1]`; `r = √(−2 ln u₁)`;
//! * `u₂ = ((w mod 2³²) / 2⁸) / 2²⁴`, from the 24 bits below bit 32, in `[0, 1)`; `φ = 2π u₂`;
//! * `z₁ = r cos φ`, `z₂ = r sin φ`, two independent standard normals.
//!
//! Words are taken [`PAIRS`] at a time: the 64 cosine normals of a batch come first, then
//! its 64 sine normals, and a field is filled from the batches in row-major order. The
//! arithmetic is `f32`, in plain operations that `pulp`'s run-time dispatch compiles for the
//! best instruction set present (eight lanes with AVX2), and it is the same sequence of IEEE
//! operations on every instruction set (Rust never fuses a multiply and an add), so the
//! numbers do not depend on the machine: `ln` is `e·ln 2 + 2·atanh((m−1)/(m+1))` by its
//! series to `s⁹` (`m ∈ [√½, √2)`), `sin` and `cos` on `|a| ≤ π/4` their Taylor series to
//! `a⁹` and `a¹⁰` after an exact reduction by quadrants. Against the same transform in `f64`
//! with the platform's `ln`, `sin` and `cos` the normals agree to a few `f32` ulps (tests).
//!
//! Consequences of the construction, all far below what a camera's noise shows: `|z|` never
//! exceeds `√(64 ln 2) ≈ 6.66` (probability of the untruncated normal beyond: 2.7e-11);
//! the angle has 2²⁴ steps.
//!
//! # Why not `rand_distr::StandardNormal` (or `ndarray-rand`) per pixel
//!
//! Up to render revision 2 the field was `rand_distr`'s ziggurat over the same words, bit for
//! bit. A ziggurat is a table lookup and a branch per draw, which does not vectorise (the
//! lookups are gathers), and one draw per word. This transform takes half a word per normal
//! and no branch; `bench-suite/benches/degrade.rs` measures it beside `ndarray-rand`'s
//! `Array::random_using(shape, StandardNormal, rng)`, which draws the ziggurat one value at a
//! time (and allocates a new array per call).

use ndarray::ArrayViewMut2;
use rand::SeedableRng;

/// `rand_pcg`'s `Mcg128Xsl64` multiplier.
const MULTIPLIER: u128 = 0x2360_ED05_1FC6_5DA4_4385_DF64_9FCC_F645;
const M2: u128 = MULTIPLIER.wrapping_mul(MULTIPLIER);
const M3: u128 = M2.wrapping_mul(MULTIPLIER);
const M4: u128 = M2.wrapping_mul(M2);

/// Words per block (4 KiB, in L1).
const BLOCK: usize = NormalStream::BLOCK_WORDS;

/// Words (pairs of normals) per batch of the transform.
pub const PAIRS: usize = 64;
const _: () = assert!(BLOCK % PAIRS == 0);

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
/// produced a block at a time, and the standard normals made from them.
pub struct NormalStream {
    /// Lane states: the states of the next four words.
    lanes: [u128; 4],
    block: [u64; BLOCK],
    /// Next unread word of `block`.
    pos: usize,
    /// The normals of the current batch.
    batch: [f32; 2 * PAIRS],
    /// Next unused normal of `batch`.
    bpos: usize,
}

impl std::fmt::Debug for NormalStream {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("NormalStream { .. }")
    }
}

impl NormalStream {
    /// Words generated per block (4 KiB, in L1).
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
            batch: [0.0; 2 * PAIRS],
            bpos: 2 * PAIRS,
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

    /// The next word (`Pcg64Mcg::next_u64`). Words and normals come from the same stream:
    /// a word taken here is not made into normals.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        if self.pos == BLOCK {
            self.refill();
        }
        let w = self.block[self.pos];
        self.pos += 1;
        w
    }

    /// The next [`PAIRS`] words (whole blocks are split into batches, so a batch never
    /// straddles two blocks once the stream has been read a batch at a time).
    fn next_words(&mut self) -> [u64; PAIRS] {
        if self.pos + PAIRS <= BLOCK {
            let w: [u64; PAIRS] = self.block[self.pos..self.pos + PAIRS]
                .try_into()
                .expect("a batch of words");
            self.pos += PAIRS;
            w
        } else {
            std::array::from_fn(|_| self.next_u64())
        }
    }

    /// One standard normal.
    #[inline]
    pub fn normal_f32(&mut self) -> f32 {
        if self.bpos == 2 * PAIRS {
            let words = self.next_words();
            pulp::Arch::new().dispatch(BoxMuller {
                words: &words,
                out: &mut self.batch,
            });
            self.bpos = 0;
        }
        let z = self.batch[self.bpos];
        self.bpos += 1;
        z
    }

    /// Fill `out` with the next standard normals (whole batches are written in place).
    pub fn fill_f32(&mut self, out: &mut [f32]) {
        let mut k = 0;
        while k < out.len() && self.bpos < 2 * PAIRS {
            out[k] = self.normal_f32();
            k += 1;
        }
        let mut chunks = out[k..].chunks_exact_mut(2 * PAIRS);
        for c in &mut chunks {
            let words = self.next_words();
            let c: &mut [f32; 2 * PAIRS] = c.try_into().expect("a batch of normals");
            pulp::Arch::new().dispatch(BoxMuller {
                words: &words,
                out: c,
            });
        }
        for v in chunks.into_remainder() {
            *v = self.normal_f32();
        }
    }
}

/// Fill `out` with standard normals for `seed`, in row-major order of `out` whatever its
/// memory layout (see the module documentation).
pub fn fill_standard_normals(mut out: ArrayViewMut2<'_, f32>, seed: u64) {
    let mut stream = NormalStream::new(seed);
    match out.as_slice_mut() {
        Some(s) => stream.fill_f32(s),
        None => {
            for mut row in out.rows_mut() {
                match row.as_slice_mut() {
                    Some(s) => stream.fill_f32(s),
                    None => row.iter_mut().for_each(|v| *v = stream.normal_f32()),
                }
            }
        }
    }
}

/// One batch of the transform under `pulp`'s dispatch.
struct BoxMuller<'a> {
    words: &'a [u64; PAIRS],
    out: &'a mut [f32; 2 * PAIRS],
}

impl pulp::WithSimd for BoxMuller<'_> {
    type Output = ();
    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, _simd: S) {
        box_muller(self.words, self.out);
    }
}

/// `1.5·2²³`: adding it to an `f32` in `[0, 2²²)` rounds it to an integer (ties to even)
/// held in the low mantissa bits of the sum.
const ROUND_F32: f32 = 12_582_912.0;

/// `ln x` for a positive normal `f32` `x`: `x = m·2^e` with `m ∈ [√½, √2)`, and
/// `ln m = 2·atanh(s)`, `s = (m − 1)/(m + 1)`, `|s| ≤ 0.1716`, by its series to `s⁹`
/// (the next term is below 1e-9 of the sum).
#[inline(always)]
fn ln_f32(x: f32) -> f32 {
    let bits = x.to_bits();
    let mut e = ((bits >> 23) as i32) - 127;
    let mut m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    m = if big { 0.5 * m } else { m };
    e += i32::from(big);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let p = 1.0 + s2 * (1.0 / 3.0 + s2 * (1.0 / 5.0 + s2 * (1.0 / 7.0 + s2 * (1.0 / 9.0))));
    e as f32 * std::f32::consts::LN_2 + 2.0 * s * p
}

/// `(sin 2πu, cos 2πu)` for `u ∈ [0, 1)`: `4u = q + f` with `q` an integer (exactly, by
/// [`ROUND_F32`]) and `|f| ≤ ½`, so `2πu = q·π/2 + a` with `|a| ≤ π/4`; Taylor series of
/// `sin a` to `a⁹` and `cos a` to `a¹⁰` (truncation below 2e-9), then the quadrant `q mod 4`
/// swaps and negates them.
#[inline(always)]
fn sin_cos_turn(u: f32) -> (f32, f32) {
    let t = 4.0 * u;
    let tq = t + ROUND_F32;
    let q = tq - ROUND_F32;
    let quadrant = tq.to_bits() & 3;
    let a = (t - q) * std::f32::consts::FRAC_PI_2;
    let a2 = a * a;
    let s = a
        * (1.0
            + a2 * (-1.0 / 6.0
                + a2 * (1.0 / 120.0 + a2 * (-1.0 / 5040.0 + a2 * (1.0 / 362_880.0)))));
    let c = 1.0
        + a2 * (-0.5
            + a2 * (1.0 / 24.0
                + a2 * (-1.0 / 720.0 + a2 * (1.0 / 40_320.0 + a2 * (-1.0 / 3_628_800.0)))));
    let (sv, cv) = if quadrant & 1 != 0 { (c, s) } else { (s, c) };
    // Quadrants 2 and 3 negate the sine, 1 and 2 the cosine (the sign bit set directly).
    let sin_sign = f32::from_bits(((quadrant & 2) << 30) | 0x3f80_0000);
    let cos_sign = f32::from_bits((((quadrant + 1) & 2) << 30) | 0x3f80_0000);
    (sv * sin_sign, cv * cos_sign)
}

/// The pair of one word's two bit fields (see the module documentation): `(z₁, z₂)`.
#[inline(always)]
fn pair(hi31: i32, lo24: i32) -> (f32, f32) {
    let u1 = (hi31 as f32 + 0.5) * (1.0 / 2_147_483_648.0);
    let u2 = lo24 as f32 * (1.0 / 16_777_216.0);
    let r = (-2.0 * ln_f32(u1)).sqrt();
    let (s, c) = sin_cos_turn(u2);
    (r * c, r * s)
}

/// The top 31 bits and the 24 bits below bit 32 of a word.
#[inline(always)]
fn fields(word: u64) -> (i32, i32) {
    ((word >> 33) as i32, ((word as u32) >> 8) as i32)
}

/// The Box–Muller transform of one word, for tests and references: `(z₁, z₂)`, the very
/// operations of a batch.
pub fn box_muller_pair(word: u64) -> (f32, f32) {
    let (hi, lo) = fields(word);
    pair(hi, lo)
}

#[inline(always)]
fn box_muller(words: &[u64; PAIRS], out: &mut [f32; 2 * PAIRS]) {
    // The two bit fields as 32-bit integers first, so that the transform runs eight lanes
    // wide.
    let mut hi = [0i32; PAIRS];
    let mut lo = [0i32; PAIRS];
    for k in 0..PAIRS {
        (hi[k], lo[k]) = fields(words[k]);
    }
    let (cos_out, sin_out) = out.split_at_mut(PAIRS);
    for k in 0..PAIRS {
        (cos_out[k], sin_out[k]) = pair(hi[k], lo[k]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;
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
    fn split_fills_continue_the_stream() {
        let mut whole = vec![0.0f32; 3000];
        NormalStream::new(11).fill_f32(&mut whole);
        for cuts in [[700usize, 701], [1, 2], [127, 128], [128, 2999], [0, 0]] {
            let mut parts = vec![0.0f32; 3000];
            let mut s = NormalStream::new(11);
            let (a, rest) = parts.split_at_mut(cuts[0]);
            s.fill_f32(a);
            let (b, c) = rest.split_at_mut(cuts[1] - cuts[0]);
            s.fill_f32(b);
            s.fill_f32(c);
            assert_eq!(whole, parts, "cuts {cuts:?}");
            let mut one = NormalStream::new(11);
            let singles: Vec<f32> = (0..3000).map(|_| one.normal_f32()).collect();
            assert_eq!(whole, singles);
        }
    }

    #[test]
    fn batches_are_the_transform_of_the_words_in_order() {
        let mut words = Pcg64Mcg::seed_from_u64(3);
        let mut z = vec![0.0f32; 5 * 2 * PAIRS];
        NormalStream::new(3).fill_f32(&mut z);
        for batch in z.chunks_exact(2 * PAIRS) {
            for k in 0..PAIRS {
                let (c, s) = box_muller_pair(words.next_u64());
                assert_eq!(
                    (batch[k].to_bits(), batch[PAIRS + k].to_bits()),
                    (c.to_bits(), s.to_bits())
                );
            }
        }
    }
}
