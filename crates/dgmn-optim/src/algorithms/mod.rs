//! The algorithms. Each implements [`crate::Optimizer`].
//!
//! | type | algorithm | source |
//! |------|-----------|--------|
//! | [`Sabo`] | SABO, the ablation variants and MISABO | Trojovský & Dehghani 2023; the DGMN-MISABO paper |
//! | [`Sca`] | Sine Cosine Algorithm | Mirjalili 2016 |
//! | [`Sfo`] | Sailfish Optimizer | Shadravan, Naji & Bardsiri 2019 |
//! | [`CmaEs`] | CMA-ES | Hansen (module [`cmaes`]) |
//! | [`LShade`] | L-SHADE | Tanabe & Fukunaga 2014 (module [`lshade`]) |
//!
//! [`AlgoSpec`] names every algorithm of the toolkit (the paper's four and
//! the shift-invariant peers) and builds it from a population size and an
//! [`crate::EvalMode`].
//!
//! Shared conventions of the implementations in this module:
//! * every random draw comes from one [`crate::Rng`] seeded with the run's
//!   seed and is made on the calling thread, in a fixed order;
//! * every evaluation goes through [`crate::Evaluator`] (counting, cap,
//!   NaN → `+inf`, best-so-far, history, observer);
//! * populations are contiguous row-major `Vec<f64>` buffers (`n × dim`)
//!   allocated once per run; nothing is allocated per agent or iteration.

pub mod cmaes;
pub mod lshade;
pub mod registry;
pub mod sabo;
mod sabo_kernels;
pub mod sca;
pub mod sfo;

pub use cmaes::CmaEs;
pub use lshade::LShade;
pub use registry::AlgoSpec;
pub use sabo::{Sabo, SaboVariant};
pub use sca::Sca;
pub use sfo::Sfo;

use crate::{Bounds, Rng};
use rand::Rng as _;

/// SplitMix64 finaliser: the documented mixing function used to derive
/// sub-seeds (for example the Sobol scramble seed) from a run seed.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Fill `pop` (`n × dim`, row-major) with points uniform in the box:
/// `x = lb + U(0,1)·(ub − lb)`, drawn row by row.
pub(crate) fn uniform_init(rng: &mut Rng, bounds: &Bounds, pop: &mut [f64]) {
    let d = bounds.dim();
    let (lo, hi) = (bounds.lower(), bounds.upper());
    for row in pop.chunks_exact_mut(d) {
        for k in 0..d {
            let u: f64 = rng.random();
            row[k] = lo[k] + u * (hi[k] - lo[k]);
        }
        bounds.clamp(row);
    }
}

/// Largest population a Sobol initialisation supports (`sobol_burley`
/// generates at most 2^16 points of one sequence).
pub const SOBOL_MAX_POINTS: usize = 1 << 16;

/// Fill `pop` (`n × dim`) with the first `n` points of an Owen-scrambled
/// Sobol sequence (`sobol_burley`, Burley 2020), mapped to the box.
///
/// The scramble seed is `splitmix64(seed ^ 0x5AB0_50B0_1000_0001)`
/// truncated to 32 bits, so different run seeds give statistically
/// independent, still low-discrepancy, point sets. `sobol_burley` has 256
/// dimensions; dimension `k ≥ 256` uses dimension `k mod 256` of a
/// sequence with the seed of block `k / 256` (a documented extension: the
/// blocks are independent randomised Sobol sets).
pub(crate) fn sobol_init(seed: u64, bounds: &Bounds, pop: &mut [f64]) {
    let d = bounds.dim();
    let (lo, hi) = (bounds.lower(), bounds.upper());
    let nd = sobol_burley::NUM_DIMENSIONS as usize;
    let base = splitmix64(seed ^ 0x5AB0_50B0_1000_0001);
    for (i, row) in pop.chunks_exact_mut(d).enumerate() {
        for k in 0..d {
            let block = (k / nd) as u64;
            let s = (splitmix64(base.wrapping_add(block)) & 0xFFFF_FFFF) as u32;
            let u = f64::from(sobol_burley::sample(i as u32, (k % nd) as u32, s));
            row[k] = lo[k] + u * (hi[k] - lo[k]);
        }
        bounds.clamp(row);
    }
}

/// Index of the smallest value (first on ties; `+inf`/NaN never win over a
/// finite value).
pub(crate) fn argmin(v: &[f64]) -> usize {
    let mut b = 0;
    for i in 1..v.len() {
        if v[i] < v[b] {
            b = i;
        }
    }
    b
}
