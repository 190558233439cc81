//! Faster ways to draw a run's random numbers, bit for bit the stream of
//! [`Rng`] (`Pcg64Mcg`).
//!
//! Drawn one at a time, every word of the 128-bit MCG waits for the previous
//! state's multiply (a dependency chain of several cycles per word). Here
//! copies of the generator jumped ahead with [`Rng::advance`] (O(log n)
//! multiplies) produce consecutive stretches of the same stream side by side,
//! so that their multiplies overlap. The words, and the state after them, are
//! those of the sequential generator (tests below).

use crate::evaluator::Rng;
use rand::RngCore;

/// Lanes of the interleaved generator.
const LANES: usize = 4;

/// Words per refill of a [`BufferedRng`] (2 KiB).
const BLOCK: usize = 256;

/// `emit(i, word_i)` for the next `4·q` words of `generator` (four stretches
/// of `q` made side by side, each `i` once), then `generator` advanced past
/// them.
#[inline(always)]
fn lanes_into(generator: &mut Rng, q: usize, mut emit: impl FnMut(usize, u64)) {
    let mut lanes: [Rng; LANES] = std::array::from_fn(|l| {
        let mut r = generator.clone();
        r.advance((l * q) as u128);
        r
    });
    for i in 0..q {
        emit(i, lanes[0].next_u64());
        emit(q + i, lanes[1].next_u64());
        emit(2 * q + i, lanes[2].next_u64());
        emit(3 * q + i, lanes[3].next_u64());
    }
    generator.advance((LANES * q) as u128);
}

/// rand's `StandardUniform` for `f64`: the top 53 bits times 2⁻⁵³.
#[inline(always)]
fn unit(w: u64) -> f64 {
    (w >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Fill `out` with uniform draws in `[0, 1)`: exactly the numbers (and the
/// generator state after them) of `for o in out { *o = rng.random::<f64>() }`,
/// faster for long slices (four interleaved stretches of the stream).
pub fn fill_uniform(rng: &mut Rng, out: &mut [f64]) {
    // Below this many draws per lane the jumps cost more than they save.
    const MIN_PER_LANE: usize = 32;
    let q = out.len() / LANES;
    let done = if q >= MIN_PER_LANE {
        lanes_into(rng, q, |i, w| out[i] = unit(w));
        LANES * q
    } else {
        0
    };
    for o in &mut out[done..] {
        *o = unit(rng.next_u64());
    }
}

/// A run's generator served from blocks of pre-drawn words: the same stream
/// as the [`Rng`] it is made from (every `next_u64`, `next_u32` and
/// `fill_bytes`, so every `rand` method over it, gives what `Rng` would
/// give), for algorithms that draw one number at a time in their inner loops.
#[derive(Clone)]
pub struct BufferedRng {
    generator: Rng,
    words: Box<[u64; BLOCK]>,
    next: usize,
}

impl std::fmt::Debug for BufferedRng {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "BufferedRng({} words left in the block)",
            BLOCK - self.next
        )
    }
}

impl BufferedRng {
    /// Serve the stream of `rng` from its current state on.
    pub fn new(rng: Rng) -> Self {
        Self {
            generator: rng,
            words: Box::new([0; BLOCK]),
            next: BLOCK,
        }
    }

    #[cold]
    fn refill(&mut self) {
        let words = &mut self.words;
        lanes_into(&mut self.generator, BLOCK / LANES, |i, w| words[i] = w);
        self.next = 0;
    }
}

impl RngCore for BufferedRng {
    #[inline]
    fn next_u32(&mut self) -> u32 {
        // As `Pcg64Mcg`: the low half of the next word.
        self.next_u64() as u32
    }

    #[inline]
    fn next_u64(&mut self) -> u64 {
        if self.next == BLOCK {
            self.refill();
        }
        let w = self.words[self.next];
        self.next += 1;
        w
    }

    fn fill_bytes(&mut self, dest: &mut [u8]) {
        rand::rand_core::impls::fill_bytes_via_next(self, dest);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng_from_seed;
    use rand::Rng as _;

    #[test]
    fn fill_uniform_is_the_sequential_stream() {
        for seed in [0u64, 1, 7, 20250, u64::MAX] {
            for len in (0..300).chain([1000, 4500, 4501, 4503]) {
                let mut a = rng_from_seed(seed);
                let mut b = rng_from_seed(seed);
                // Start mid-stream, as the algorithms do.
                for _ in 0..(seed % 5) {
                    a.next_u64();
                    b.next_u64();
                }
                let mut got = vec![0.0; len];
                fill_uniform(&mut a, &mut got);
                let want: Vec<f64> = (0..len).map(|_| b.random::<f64>()).collect();
                assert!(
                    got.iter()
                        .zip(&want)
                        .all(|(x, y)| x.to_bits() == y.to_bits()),
                    "seed {seed}, length {len}"
                );
                assert_eq!(
                    a.next_u64(),
                    b.next_u64(),
                    "state after, seed {seed}, length {len}"
                );
            }
        }
    }

    #[test]
    fn buffered_rng_is_the_sequential_stream_under_mixed_use() {
        for seed in [3u64, 99, 20250] {
            let mut a = BufferedRng::new(rng_from_seed(seed));
            let mut b = rng_from_seed(seed);
            let mut pick = rng_from_seed(seed ^ 0xABCD);
            for step in 0..20_000 {
                match pick.random_range(0..6) {
                    0 => assert_eq!(a.next_u64(), b.next_u64(), "u64 at {step}"),
                    1 => assert_eq!(a.next_u32(), b.next_u32(), "u32 at {step}"),
                    2 => assert_eq!(
                        a.random::<f64>().to_bits(),
                        b.random::<f64>().to_bits(),
                        "f64 at {step}"
                    ),
                    3 => {
                        let n = pick.random_range(1..70usize);
                        assert_eq!(
                            a.random_range(0..n),
                            b.random_range(0..n),
                            "range at {step}"
                        );
                    }
                    4 => {
                        let (mut x, mut y) = ([0u8; 13], [0u8; 13]);
                        a.fill_bytes(&mut x);
                        b.fill_bytes(&mut y);
                        assert_eq!(x, y, "bytes at {step}");
                    }
                    _ => assert_eq!(
                        a.random_range(-1.0..=1.0f64).to_bits(),
                        b.random_range(-1.0..=1.0f64).to_bits(),
                        "float range at {step}"
                    ),
                }
            }
        }
    }
}
