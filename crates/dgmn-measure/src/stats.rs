//! Robust statistics shared by the measurements.

/// The σ factor of a normal distribution truncated at ±3σ: the standard deviation of the
/// values within 3σ of the mean is `0.986578 σ` (`1 − 6φ(3)/(2Φ(3) − 1) = 0.973337` in
/// variance).
const CLIP3_SIGMA_FACTOR: f64 = 0.986_578;

/// The σ of `values` by iterative 3σ clipping (clip around the mean, recompute, until nothing
/// changes or 10 rounds), corrected for the truncation so that it is unbiased for normal data.
/// Unlike the MAD it is not quantised by 8-bit data (every kept value moves it). `None` for
/// fewer than 2 values.
pub fn clipped_sigma(values: &[f64]) -> Option<f64> {
    if values.len() < 2 {
        return None;
    }
    let mut lo = f64::NEG_INFINITY;
    let mut hi = f64::INFINITY;
    let mut last = usize::MAX;
    let mut sd = 0.0;
    for _ in 0..10 {
        let (mut n, mut s, mut s2) = (0usize, 0.0, 0.0);
        for &v in values {
            if v >= lo && v <= hi {
                n += 1;
                s += v;
                s2 += v * v;
            }
        }
        if n < 2 {
            break;
        }
        let mean = s / n as f64;
        sd = ((s2 / n as f64 - mean * mean).max(0.0) * n as f64 / (n as f64 - 1.0)).sqrt();
        if n == last {
            break;
        }
        last = n;
        lo = mean - 3.0 * sd;
        hi = mean + 3.0 * sd;
    }
    Some(sd / CLIP3_SIGMA_FACTOR)
}

/// The median (mean of the two middle values for even counts); `None` when empty. Sorts `v`.
pub fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    Some(if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    #[test]
    fn clipped_sigma_is_unbiased_for_normals_and_robust_to_outliers() {
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let mut v: Vec<f64> = (0..200_000)
            .map(|_| 0.7 * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng))
            .collect();
        let s = clipped_sigma(&v).unwrap();
        assert!((s / 0.7 - 1.0).abs() < 0.005, "{s}");
        v.extend(std::iter::repeat_n(50.0, 2000)); // 1 % gross outliers
        let s = clipped_sigma(&v).unwrap();
        assert!((s / 0.7 - 1.0).abs() < 0.01, "{s}");
        assert_eq!(clipped_sigma(&[1.0]), None);
    }

    #[test]
    fn median_even_odd() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut [4.0, 1.0, 3.0, 2.0]), Some(2.5));
        assert_eq!(median(&mut []), None);
    }
}
