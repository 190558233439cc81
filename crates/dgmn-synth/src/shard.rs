//! `--shard K/M`: which indices one machine of a job array generates.
//!
//! Shard `K` of `M` (1 ≤ K ≤ M) owns the indices `i` with `i mod M = K − 1`
//! (interleaved, so every shard gets the same mix of shapes and the same
//! load). The shards of one `M` are disjoint and together cover `0..count`.
//! A sample's content never depends on the shard that generates it.

use std::fmt;
use std::str::FromStr;

use crate::SynthError;

/// One shard `K/M` of a dataset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    k: u32,
    m: u32,
}

impl Shard {
    /// The whole dataset (shard 1/1).
    pub const WHOLE: Shard = Shard { k: 1, m: 1 };

    /// Shard `k` of `m` (1 ≤ k ≤ m).
    pub fn new(k: u32, m: u32) -> Result<Self, SynthError> {
        if m == 0 {
            return Err(SynthError::BadShard(format!(
                "{k}/{m}: the number of shards M must be at least 1"
            )));
        }
        if k == 0 || k > m {
            return Err(SynthError::BadShard(format!(
                "{k}/{m}: K must be between 1 and M = {m} (shards are numbered from 1)"
            )));
        }
        Ok(Shard { k, m })
    }

    /// K (1-based).
    pub fn k(&self) -> u32 {
        self.k
    }

    /// M.
    pub fn m(&self) -> u32 {
        self.m
    }

    /// Whether this is the whole dataset (M = 1).
    pub fn is_whole(&self) -> bool {
        self.m == 1
    }

    /// Whether this shard owns sample `index`.
    pub fn contains(&self, index: u64) -> bool {
        index % u64::from(self.m) == u64::from(self.k - 1)
    }

    /// The indices this shard owns among `0..count`, ascending.
    pub fn indices(&self, count: u64) -> impl Iterator<Item = u64> + Clone + use<> {
        (u64::from(self.k - 1)..count).step_by(self.m as usize)
    }

    /// How many of `0..count` this shard owns.
    pub fn len(&self, count: u64) -> u64 {
        let start = u64::from(self.k - 1);
        if count <= start {
            0
        } else {
            (count - start).div_ceil(u64::from(self.m))
        }
    }

    /// Whether this shard owns none of `0..count`.
    pub fn is_empty(&self, count: u64) -> bool {
        self.len(count) == 0
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.k, self.m)
    }
}

impl FromStr for Shard {
    type Err = SynthError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let bad = || {
            SynthError::BadShard(format!(
                "{s:?}: expected K/M with integers 1 ≤ K ≤ M, e.g. 3/8"
            ))
        };
        let (k, m) = s.trim().split_once('/').ok_or_else(bad)?;
        let k: u32 = k.trim().parse().map_err(|_| bad())?;
        let m: u32 = m.trim().parse().map_err(|_| bad())?;
        Shard::new(k, m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_reject() {
        assert_eq!("2/5".parse::<Shard>().unwrap(), Shard::new(2, 5).unwrap());
        for bad in ["3/2", "0/2", "1/0", "a/b", "2", "-1/3", "1/2/3", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad} accepted");
        }
    }

    #[test]
    fn shards_partition_the_indices() {
        for count in [0u64, 1, 2, 7, 10, 33] {
            for m in 1..6u32 {
                let mut all: Vec<u64> = Vec::new();
                for k in 1..=m {
                    let s = Shard::new(k, m).unwrap();
                    let idx: Vec<u64> = s.indices(count).collect();
                    assert_eq!(idx.len() as u64, s.len(count));
                    assert!(idx.iter().all(|&i| s.contains(i)));
                    all.extend(idx);
                }
                all.sort_unstable();
                assert_eq!(all, (0..count).collect::<Vec<_>>());
            }
        }
    }
}
