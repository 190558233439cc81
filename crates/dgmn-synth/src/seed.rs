//! Sub-seed derivation: everything about sample `i` follows from `(seed, i)`.
//!
//! The mixing is [SplitMix64](https://prng.di.unimi.it/splitmix64.c)
//! (Steele, Lea and Flood's finaliser), applied twice:
//!
//! ```text
//! sample_seed(seed, i) = splitmix64(splitmix64(seed) XOR i)
//! stream(sample_seed, k) = splitmix64(sample_seed + k * 0x9E3779B97F4A7C15)   (wrapping)
//! ```
//!
//! Each random choice of a sample (which fit it is drawn around, the
//! parameter jitter, the droplet (shape and geometry), the noise) has its own stream
//! `k` (see [`Stream`]) and its own `Pcg64Mcg` generator seeded from it, so a
//! change to how one choice consumes random numbers never shifts the others.
//! Nothing depends on thread ids, shard layout, wall-clock time or the order
//! in which samples are generated.

use rand::SeedableRng;
use rand_pcg::Pcg64Mcg;

const GOLDEN: u64 = 0x9E37_79B9_7F4A_7C15;

/// The SplitMix64 finaliser (a bijection of `u64` with good avalanche).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(GOLDEN);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of sample `index` of a dataset generated with `seed`.
pub fn sample_seed(seed: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed) ^ index)
}

/// The independent random streams of one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Which fit (centre of the parameter cloud) the sample is drawn around.
    Fit = 2,
    /// The jitter of the parameters in the normalised box.
    Jitter = 3,
    /// The droplet geometry (size, position, satellites, …).
    Droplet = 4,
    /// The sensor noise of the degraded image.
    Noise = 5,
    /// Which window of a sharp source image is cropped ([`crate::folder`]).
    Crop = 6,
}

/// The seed of stream `stream` of a sample whose seed is `sample_seed`.
pub fn stream_seed(sample_seed: u64, stream: Stream) -> u64 {
    splitmix64(sample_seed.wrapping_add((stream as u64).wrapping_mul(GOLDEN)))
}

/// A generator for stream `stream` of a sample.
pub fn stream_rng(sample_seed: u64, stream: Stream) -> Pcg64Mcg {
    Pcg64Mcg::seed_from_u64(stream_seed(sample_seed, stream))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values() {
        // First outputs of the reference splitmix64.c generator seeded with 0:
        // next() returns splitmix64(state) with state advanced by GOLDEN first,
        // i.e. our splitmix64(0), splitmix64(GOLDEN), ...
        assert_eq!(splitmix64(0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(splitmix64(GOLDEN), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn seeds_differ_across_indices_seeds_and_streams() {
        let mut seen = std::collections::HashSet::new();
        for seed in 0..4u64 {
            for i in 0..256u64 {
                let s = sample_seed(seed, i);
                assert!(seen.insert(s), "collision at seed {seed} index {i}");
                let streams = [
                    Stream::Fit,
                    Stream::Jitter,
                    Stream::Droplet,
                    Stream::Noise,
                    Stream::Crop,
                ];
                let subs: std::collections::HashSet<u64> =
                    streams.iter().map(|&k| stream_seed(s, k)).collect();
                assert_eq!(subs.len(), streams.len());
            }
        }
    }
}
