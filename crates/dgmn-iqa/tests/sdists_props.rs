//! Properties of the weight-free `sdists` metric: identity, symmetry, bounds, and monotone
//! response to increasing blur and noise on a droplet image.

use dgmn_iqa::{Metric, Sdists, sdists};
use ndarray::Array2;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};

fn droplet(rows: usize, cols: usize, edge: f64) -> Array2<f32> {
    Array2::from_shape_fn((rows, cols), |(r, c)| {
        let d = ((r as f64 - rows as f64 / 2.0).powi(2) + (c as f64 - cols as f64 / 2.3).powi(2))
            .sqrt();
        (0.15 + 0.7 * 0.5 * (1.0 + ((d - rows as f64 / 5.0) / edge).tanh())) as f32
    })
}

fn with_noise(img: &Array2<f32>, sigma: f64, seed: u64) -> Array2<f32> {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let n = Normal::new(0.0, sigma).unwrap();
    img.mapv(|v| v + n.sample(&mut rng) as f32)
}

fn image_strategy() -> impl Strategy<Value = (Array2<f32>, Array2<f32>)> {
    (3usize..40, 3usize..40).prop_flat_map(|(r, c)| {
        (
            proptest::collection::vec(0.0f32..1.0, r * c),
            proptest::collection::vec(0.0f32..1.0, r * c),
        )
            .prop_map(move |(a, b)| {
                (
                    Array2::from_shape_vec((r, c), a).unwrap(),
                    Array2::from_shape_vec((r, c), b).unwrap(),
                )
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn identity_symmetry_bounds((a, b) in image_strategy()) {
        prop_assert_eq!(sdists(&a, &a).unwrap(), 0.0);
        let ab = sdists(&a, &b).unwrap();
        let ba = sdists(&b, &a).unwrap();
        prop_assert_eq!(ab, ba);
        prop_assert!((0.0..=1.0).contains(&ab), "{}", ab);
    }
}

#[test]
fn prepared_equals_free_function() {
    let a = droplet(64, 80, 1.5);
    let b = droplet(64, 80, 3.0);
    let p = Sdists.prepare(&a).unwrap();
    assert_eq!(p.distance(&b).unwrap(), sdists(&a, &b).unwrap());
    assert_eq!(p.distance(&a).unwrap(), 0.0);
}

#[test]
fn monotone_in_blur() {
    let reference = droplet(230, 230, 1.0);
    let p = Sdists.prepare(&reference).unwrap();
    let mut last = 0.0;
    for edge in [1.5, 2.5, 4.0, 6.0, 9.0] {
        let d = p.distance(&droplet(230, 230, edge)).unwrap();
        assert!(d > last, "edge {edge}: {d} <= {last}");
        last = d;
    }
}

#[test]
fn monotone_in_noise() {
    let reference = droplet(230, 230, 2.0);
    let p = Sdists.prepare(&reference).unwrap();
    let mut last = 0.0;
    for sigma in [0.005, 0.01, 0.02, 0.04, 0.08] {
        let d = p.distance(&with_noise(&reference, sigma, 7)).unwrap();
        assert!(d > last, "sigma {sigma}: {d} <= {last}");
        last = d;
    }
}

#[test]
fn sensitive_to_shift() {
    let a = droplet(230, 230, 2.0);
    let mut b = a.clone();
    for r in 0..230 {
        for c in 0..230 {
            b[[r, c]] = a[[r, (c + 6).min(229)]];
        }
    }
    assert!(sdists(&a, &b).unwrap() > 0.01);
}
