//! Parameter jitter in the normalised search box.
//!
//! A sample's parameters are drawn around a fit `c` (its position in the
//! normalised box `[lo, hi]^d`, `(0, 100)^d` for DGMN): coordinate `j` is
//! `clamp(c_j + u_j · jitter · (hi − lo), lo, hi)` with `u_j` uniform in
//! `[−1, 1]`, independently per coordinate. `jitter = 0.1` therefore moves
//! every parameter by at most ±10 % of its range (Table 3, or the ranges
//! given), and `jitter = 0` reproduces the fit exactly. Uniform rather than
//! Gaussian so that the spread is bounded and the clamping only piles mass
//! on the box faces when a fit sits within `jitter` of them.

use rand::Rng;

/// The largest accepted jitter (a full box width: any point of the box).
pub const MAX_JITTER: f64 = 1.0;

/// Draw a jittered point around `centre` into `out` (same length).
pub fn jitter_into<R: Rng + ?Sized>(
    centre: &[f64],
    jitter: f64,
    lo: f64,
    hi: f64,
    rng: &mut R,
    out: &mut [f64],
) {
    debug_assert_eq!(centre.len(), out.len());
    let half = jitter * (hi - lo);
    for (o, &c) in out.iter_mut().zip(centre) {
        let u: f64 = rng.random_range(-1.0..=1.0);
        *o = (c + u * half).clamp(lo, hi);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn bounded_clamped_and_zero_is_identity() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let c = [50.0, 1.0, 99.5];
        let mut out = [0.0; 3];
        let (mut lo_hit, mut spread) = (false, 0.0f64);
        for _ in 0..2000 {
            jitter_into(&c, 0.1, 0.0, 100.0, &mut rng, &mut out);
            for (o, ci) in out.iter().zip(&c) {
                assert!((0.0..=100.0).contains(o));
                assert!((o - ci).abs() <= 10.0 + 1e-12);
            }
            lo_hit |= out[1] == 0.0;
            spread = spread.max((out[0] - 50.0).abs());
        }
        assert!(lo_hit, "clamping at the lower face never happened");
        assert!(spread > 9.0, "spread {spread} too small for ±10");
        jitter_into(&c, 0.0, 0.0, 100.0, &mut rng, &mut out);
        assert_eq!(out, c);
    }
}
