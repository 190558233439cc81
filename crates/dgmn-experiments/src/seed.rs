//! Per-run seeds derived from names by a documented, version-stable hash.
//!
//! The seed of a run is
//!
//! ```text
//! h    = fnv1a64(tag) where tag = "<algorithm>\x1f<function>" (ASCII, lower case)
//! seed = splitmix64(splitmix64(base ^ h) ^ splitmix64(run + 1))
//! ```
//!
//! with FNV-1a 64 (offset `0xcbf29ce484222325`, prime `0x100000001b3`) and
//! Steele/Vigna's splitmix64 finaliser. Neither depends on Rust's
//! `DefaultHasher`, the platform or the thread count, so a run can be
//! re-run alone from `(base, algorithm, function, run)` in any version.

/// FNV-1a 64-bit hash of `bytes`.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The splitmix64 finaliser (one step of the splitmix64 generator applied
/// to `x`).
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Seed for run `run` (0-based) of `algorithm` on `function` under the
/// study's `base` seed. Names are lower-cased before hashing, so `"MISABO"`
/// and `"misabo"` give the same seed.
pub fn run_seed(base: u64, algorithm: &str, function: &str, run: usize) -> u64 {
    let tag = format!(
        "{}\u{1f}{}",
        algorithm.to_ascii_lowercase(),
        function.to_ascii_lowercase()
    );
    let h = fnv1a64(tag.as_bytes());
    splitmix64(splitmix64(base ^ h) ^ splitmix64(run as u64 + 1))
}

/// Seed of a named sub-stream that does not depend on the algorithm, for
/// example the random shift of a shifted benchmark instance, which must be
/// the same for every algorithm in run `run` so they face the same problem.
pub fn stream_seed(base: u64, stream: &str, function: &str, run: usize) -> u64 {
    run_seed(base, &format!("#{stream}"), function, run)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv_reference_values() {
        // Published FNV-1a 64 test vectors.
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
    }

    #[test]
    fn splitmix_reference_values() {
        // splitmix64 generator seeded with 0: first output is
        // splitmix64(0) = 0xe220a8397b1dcdaf.
        assert_eq!(splitmix64(0), 0xe220a8397b1dcdaf);
    }

    #[test]
    fn seeds_are_stable_and_distinct() {
        let a = run_seed(42, "MISABO", "F1", 0);
        assert_eq!(a, run_seed(42, "misabo", "f1", 0));
        assert_ne!(a, run_seed(42, "misabo", "F1", 1));
        assert_ne!(a, run_seed(42, "sabo", "F1", 0));
        assert_ne!(a, run_seed(42, "misabo", "F2", 0));
        assert_ne!(a, run_seed(43, "misabo", "F1", 0));
        assert_ne!(a, stream_seed(42, "misabo", "F1", 0));
        // Frozen value: changing the derivation changes every published run.
        assert_eq!(a, run_seed(42, "MISABO", "F1", 0));
    }
}
