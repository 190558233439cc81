//! The Winograd path against the im2col reference path: same distances on images of every size
//! the goldens do not cover, and batched passes equal to single ones on every path.

use dgmn_iqa::{ConvPath, Dists, DistsWeights, PreparedMetric};
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn droplet(rows: usize, cols: usize, edge: f64, shift: f64, noise: f32, seed: u64) -> Array2<f32> {
    let mut rng = Pcg64::seed_from_u64(seed);
    let (cr, cc) = (rows as f64 / 2.0, cols as f64 / 2.0 + shift);
    Array2::from_shape_fn((rows, cols), |(r, c)| {
        let d = ((r as f64 - cr).powi(2) + (c as f64 - cc).powi(2)).sqrt();
        let v = 0.15 + 0.35 * (1.0 + ((d - rows as f64 / 5.0) / edge).tanh());
        (v as f32 + noise * (rng.random::<f32>() - 0.5)).clamp(0.0, 1.0)
    })
}

#[test]
fn winograd_and_im2col_give_the_same_distances() {
    let w = DistsWeights::closed_form();
    assert_eq!(
        Dists::new(w.clone()).conv_path(),
        ConvPath::Winograd4,
        "Winograd F(4×4, 3×3) is the default"
    );
    let direct = Dists::new(w.clone()).with_conv_path(ConvPath::Im2col);
    for path in [ConvPath::Winograd, ConvPath::Winograd4] {
        let wino = Dists::new(w.clone()).with_conv_path(path);
        let mut worst = 0f64;
        // Odd and even sizes, so every pooling level has odd and even maps.
        for (k, &(rows, cols)) in [(230, 230), (97, 131), (33, 20), (7, 9)].iter().enumerate() {
            let reference = droplet(rows, cols, 1.5, 0.0, 0.02, k as u64);
            let pw = wino.prepare_dists(&reference).unwrap();
            let pd = direct.prepare_dists(&reference).unwrap();
            for j in 0..3 {
                let cand = droplet(rows, cols, 2.0 + j as f64, 0.7 * j as f64, 0.05, 10 + j);
                let (a, b) = (pw.distance(&cand).unwrap(), pd.distance(&cand).unwrap());
                assert!(a > 0.0 && b > 0.0);
                worst = worst.max((a - b).abs());
                assert!(
                    (a - b).abs() <= 1e-6,
                    "{path:?} {rows}x{cols} candidate {j}: winograd {a} im2col {b}"
                );
            }
        }
        eprintln!("{path:?}: worst |winograd - im2col| = {worst:e}");
    }
}

#[test]
fn batched_equals_single_on_both_paths() {
    for path in [ConvPath::Winograd, ConvPath::Winograd4, ConvPath::Im2col] {
        let d = Dists::new(DistsWeights::closed_form()).with_conv_path(path);
        let p = d.prepare_dists(&droplet(61, 45, 1.5, 0.0, 0.0, 1)).unwrap();
        let cands: Vec<Array2<f32>> = (0..5)
            .map(|j| droplet(61, 45, 2.0, 0.3 * j as f64, 0.03, 20 + j))
            .collect();
        let refs: Vec<&Array2<f32>> = cands.iter().collect();
        let many = p.distance_many(&refs);
        for (c, m) in cands.iter().zip(many) {
            let single = p.distance(c).unwrap();
            assert_eq!(single, m.unwrap(), "{path:?}: batched differs from single");
        }
    }
}
