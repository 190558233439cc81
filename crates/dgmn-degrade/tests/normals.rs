//! The noise field's normals ([`NormalStream`], [`fill_standard_normals`]): the words are
//! `rand_pcg`'s, the transform agrees with an `f64` Box–Muller through the platform's
//! `ln`, `sqrt`, `sin` and `cos`, and the numbers are standard normal by statistics that
//! could fail (moments, tail frequencies, a χ² over 60 bins, correlations).

use dgmn_degrade::noise::fill_standard_normals;
use dgmn_degrade::normals::{NormalStream, PAIRS, box_muller_pair};
use ndarray::{Array2, Axis, Slice};
use proptest::prelude::*;
use rand::{RngCore, SeedableRng};
use rand_pcg::Pcg64Mcg;

/// The transform of one word in `f64` with the platform's functions, from the same uniforms
/// (`u₁` as the `f32` the stream uses, so that only the functions are compared).
fn reference_pair(word: u64) -> (f64, f64) {
    let hi = (word >> 33) as i32;
    let lo = ((word as u32) >> 8) as i32;
    let u1 = ((hi as f32 + 0.5) * (1.0 / 2_147_483_648.0)) as f64;
    let u2 = lo as f64 / 16_777_216.0;
    let r = (-2.0 * u1.ln()).sqrt();
    let phi = 2.0 * std::f64::consts::PI * u2;
    (r * phi.cos(), r * phi.sin())
}

/// The normals of `seed` by the documented order (batches of [`PAIRS`] words: their cosine
/// normals, then their sine normals), from `Pcg64Mcg` and [`reference_pair`].
fn reference(seed: u64, len: usize) -> Vec<f64> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut out = Vec::with_capacity(len + 2 * PAIRS);
    while out.len() < len {
        let pairs: Vec<(f64, f64)> = (0..PAIRS).map(|_| reference_pair(rng.next_u64())).collect();
        out.extend(pairs.iter().map(|p| p.0));
        out.extend(pairs.iter().map(|p| p.1));
    }
    out.truncate(len);
    out
}

fn normals(seed: u64, len: usize) -> Vec<f32> {
    let mut z = vec![0.0f32; len];
    NormalStream::new(seed).fill_f32(&mut z);
    z
}

#[test]
fn the_transform_agrees_with_f64_and_the_platform_functions() {
    let mut worst = 0.0f64;
    for seed in [0u64, 1, 99, u64::MAX] {
        let ours = normals(seed, 200_000);
        for (k, (a, b)) in ours.iter().zip(reference(seed, ours.len())).enumerate() {
            // A few f32 rounding steps of the value (an ulp of 6 is 4.8e-7).
            let err = (*a as f64 - b).abs() / (1.0 + b.abs());
            worst = worst.max(err);
            assert!(err <= 3e-7, "seed {seed}, normal {k}: {a} against {b}");
        }
    }
    // And at the extremes of the uniforms: u₁ at its smallest and at 1, every quadrant edge.
    for hi in [0u64, 1, 2, (1 << 31) - 2, (1 << 31) - 1] {
        for lo in [0u64, 1, 1 << 22, 1 << 23, 3 << 22, (1 << 24) - 1] {
            let word = (hi << 33) | (lo << 8);
            let (c, s) = box_muller_pair(word);
            let (rc, rs) = reference_pair(word);
            assert!(
                (c as f64 - rc).abs() <= 3e-7 * (1.0 + rc.abs())
                    && (s as f64 - rs).abs() <= 3e-7 * (1.0 + rs.abs()),
                "word {word:#x}"
            );
            assert!(c.is_finite() && s.is_finite());
        }
    }
    eprintln!("largest difference from the f64 transform, relative to 1 + |z|: {worst:.2e}");
    assert!(worst > 0.0, "the f32 transform is not the f64 one");
}

#[test]
fn the_normals_are_standard_normal() {
    let n = 4_000_000;
    let z: Vec<f64> = normals(2026, n).iter().map(|&v| v as f64).collect();
    let nf = n as f64;
    let mean = z.iter().sum::<f64>() / nf;
    let m2 = z.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / nf;
    let m3 = z.iter().map(|v| (v - mean).powi(3)).sum::<f64>() / nf;
    let m4 = z.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / nf;
    // Five standard errors of each statistic under the normal law.
    assert!(mean.abs() < 5.0 / nf.sqrt(), "mean {mean}");
    assert!((m2 - 1.0).abs() < 5.0 * (2.0 / nf).sqrt(), "variance {m2}");
    assert!(m3.abs() < 5.0 * (15.0 / nf).sqrt(), "third moment {m3}");
    assert!(
        (m4 - 3.0).abs() < 5.0 * (96.0 / nf).sqrt(),
        "fourth moment {m4}"
    );
    // Two-sided tail frequencies against erfc(k/√2).
    for (k, p) in [
        (1.0, 0.317_310_507_862_914_1),
        (2.0, 0.045_500_263_896_358_4),
        (3.0, 0.002_699_796_063_260_2),
        (4.0, 6.334_248_366_623_996e-5),
        (4.5, 6.795_346_249_460_3e-6),
    ] {
        let got = z.iter().filter(|v| v.abs() > k).count() as f64 / nf;
        let se = (p * (1.0 - p) / nf).sqrt();
        assert!(
            (got - p).abs() < 5.0 * se,
            "P(|z| > {k}) = {got}, expected {p}"
        );
    }
    assert!(
        z.iter().all(|v| v.abs() <= 6.67),
        "beyond the transform's bound"
    );
    // χ² over 60 equal-width bins on [−6, 6] (plus the two tails, merged into the end bins),
    // the bin probabilities by Simpson's rule on the density.
    let edges: Vec<f64> = (0..=60).map(|i| -6.0 + 0.2 * i as f64).collect();
    let density = |x: f64| (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
    let simpson = |a: f64, b: f64| {
        let m = 200;
        let h = (b - a) / m as f64;
        let mut s = density(a) + density(b);
        for i in 1..m {
            s += density(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    };
    let mut probs: Vec<f64> = edges.windows(2).map(|w| simpson(w[0], w[1])).collect();
    let tail = (1.0 - probs.iter().sum::<f64>()) / 2.0;
    probs[0] += tail;
    probs[59] += tail;
    let mut counts = [0usize; 60];
    for v in &z {
        counts[(((v + 6.0) / 0.2).floor().clamp(0.0, 59.0)) as usize] += 1;
    }
    let chi2: f64 = counts
        .iter()
        .zip(&probs)
        .map(|(&c, &p)| (c as f64 - nf * p).powi(2) / (nf * p))
        .sum();
    // 59 degrees of freedom: the 0.999 quantile is 99.6.
    assert!(chi2 < 99.6, "χ² = {chi2} over 60 bins");
    // The two normals of a pair, and neighbours in the field, are uncorrelated.
    let corr =
        |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>() / a.len() as f64;
    let (mut c_pair, mut pairs) = (0.0, 0usize);
    for batch in z.chunks_exact(2 * PAIRS) {
        c_pair += corr(&batch[..PAIRS], &batch[PAIRS..]) * PAIRS as f64;
        pairs += PAIRS;
    }
    let c_pair = c_pair / pairs as f64;
    assert!(
        c_pair.abs() < 5.0 / (pairs as f64).sqrt(),
        "pair correlation {c_pair}"
    );
    let lag1 = corr(&z[..n - 1], &z[1..]);
    assert!(lag1.abs() < 5.0 / nf.sqrt(), "lag-1 correlation {lag1}");
    // r² = z₁² + z₂² of a pair is exponential with mean 2: its mean and P(r² > 9).
    let r2: Vec<f64> = z
        .chunks_exact(2 * PAIRS)
        .flat_map(|b| (0..PAIRS).map(move |k| b[k] * b[k] + b[PAIRS + k] * b[PAIRS + k]))
        .collect();
    let m = r2.len() as f64;
    let mean_r2 = r2.iter().sum::<f64>() / m;
    assert!(
        (mean_r2 - 2.0).abs() < 5.0 * 2.0 / m.sqrt(),
        "mean r² {mean_r2}"
    );
    let p9 = (-4.5f64).exp();
    let got9 = r2.iter().filter(|&&v| v > 9.0).count() as f64 / m;
    assert!(
        (got9 - p9).abs() < 5.0 * (p9 * (1.0 - p9) / m).sqrt(),
        "P(r² > 9) = {got9}"
    );
}

#[test]
fn seeds_give_different_fields() {
    let a = normals(1, 1000);
    let b = normals(2, 1000);
    assert_ne!(a, b);
    assert_eq!(a, normals(1, 1000));
}

#[test]
fn fill_standard_normals_is_row_major_in_any_layout() {
    let (h, w) = (37, 53);
    let seed = 12;
    let want = Array2::from_shape_vec((h, w), normals(seed, h * w)).unwrap();

    // Standard layout.
    let mut a = Array2::<f32>::zeros((h, w));
    fill_standard_normals(a.view_mut(), seed);
    assert_eq!(a, want);

    // Contiguous rows with a gap between them (a column window of a wider array).
    let mut wide = Array2::<f32>::zeros((h, w + 9));
    let window = Slice::from(4..4 + w);
    fill_standard_normals(wide.slice_axis_mut(Axis(1), window), seed);
    assert_eq!(wide.slice_axis(Axis(1), window), want);
    assert!(
        wide.slice_axis(Axis(1), Slice::from(..4))
            .iter()
            .all(|&v| v == 0.0)
    );

    // Transposed (column-major memory) and reversed rows: still the logical row-major order.
    let mut t = Array2::<f32>::zeros((w, h));
    fill_standard_normals(t.view_mut().reversed_axes(), seed);
    assert_eq!(t.t(), want);
    let mut r = Array2::<f32>::zeros((h, w));
    let mut reversed = r.view_mut();
    reversed.invert_axis(Axis(1));
    fill_standard_normals(reversed, seed);
    let mut back = r.view();
    back.invert_axis(Axis(1));
    assert_eq!(back, want);
}

/// One step of a mixed use of the stream.
#[derive(Debug, Clone)]
enum Op {
    Fill(usize),
    Normal,
    Word,
}

fn op() -> impl Strategy<Value = Op> {
    prop_oneof![
        4 => (0usize..700).prop_map(Op::Fill),
        1 => Just(Op::Normal),
        1 => Just(Op::Word),
    ]
}

/// The documented semantics, written plainly: `rand_pcg`'s words; a batch of normals takes
/// the next [`PAIRS`] words when the last batch is used up; a raw word is the next word.
struct Model {
    rng: Pcg64Mcg,
    batch: Vec<f32>,
}

impl Model {
    fn normal(&mut self) -> f32 {
        if self.batch.is_empty() {
            let pairs: Vec<(f32, f32)> = (0..PAIRS)
                .map(|_| box_muller_pair(self.rng.next_u64()))
                .collect();
            let mut b: Vec<f32> = pairs.iter().map(|p| p.0).collect();
            b.extend(pairs.iter().map(|p| p.1));
            b.reverse();
            self.batch = b;
        }
        self.batch.pop().unwrap()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any sequence of fills of any lengths, single draws and raw words is the plain model
    /// doing the same in the same order.
    #[test]
    fn any_split_of_the_stream_is_the_model(seed in any::<u64>(),
                                            ops in prop::collection::vec(op(), 1..24)) {
        let mut ours = NormalStream::new(seed);
        let mut model = Model { rng: Pcg64Mcg::seed_from_u64(seed), batch: Vec::new() };
        for (step, op) in ops.iter().enumerate() {
            match *op {
                Op::Fill(n) => {
                    let mut got = vec![0.0f32; n];
                    ours.fill_f32(&mut got);
                    for (k, v) in got.iter().enumerate() {
                        prop_assert_eq!(v.to_bits(), model.normal().to_bits(), "step {}, draw {}", step, k);
                    }
                }
                Op::Normal => prop_assert_eq!(ours.normal_f32().to_bits(), model.normal().to_bits(), "step {}", step),
                Op::Word => prop_assert_eq!(ours.next_u64(), model.rng.next_u64(), "step {}", step),
            }
        }
    }
}

#[test]
fn the_stream_matches_numpy_goldens() {
    // `tools/normals_goldens.py`: the seeding, the words and the transform written
    // independently in Python integers and NumPy float64.
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../fixtures/degrade/normals_goldens.json"
    );
    let text = std::fs::read_to_string(path).expect("fixtures/degrade/normals_goldens.json");
    let golden: serde_json::Value = serde_json::from_str(&text).unwrap();
    let cases = golden["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 3);
    for case in cases {
        let seed = case["seed"].as_u64().unwrap();
        let want: Vec<f64> = case["normals"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let got = normals(seed, want.len());
        for (k, (a, b)) in got.iter().zip(&want).enumerate() {
            let err = (*a as f64 - b).abs() / (1.0 + b.abs());
            assert!(
                err <= 3e-7,
                "seed {seed}, normal {k}: {a} against NumPy's {b}"
            );
        }
    }
}
