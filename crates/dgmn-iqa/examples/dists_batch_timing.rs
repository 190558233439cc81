//! Side-by-side timing of DISTS per candidate: 16 single forwards against one
//! batched pass of the same 16 candidates, alternated so both see the same
//! machine load: `cargo run --release -p dgmn-iqa --example dists_batch_timing
//! [rounds] [batch] [winograd|winograd4|im2col|both|all]`. Closed-form weights (speed does not
//! depend on them; `DISTS_WEIGHTS=FILE` loads others). `tools/dists_vs_pytorch.sh` runs it beside DISTS_pytorch.

use dgmn_iqa::{ConvPath, Dists, DistsWeights, PreparedMetric};
use ndarray::Array2;
use std::time::Instant;

fn droplet(edge: f64, shift: f64) -> Array2<f32> {
    Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f64 - 115.0).powi(2) + (c as f64 - 115.0 - shift).powi(2)).sqrt();
        (0.15 + 0.7 * 0.5 * (1.0 + ((d - 40.0) / edge).tanh())) as f32
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let rounds: usize = args.get(1).map_or(3, |s| s.parse().expect("rounds"));
    let batch: usize = args.get(2).map_or(16, |s| s.parse().expect("batch"));
    let paths = match args.get(3).map_or("winograd4", String::as_str) {
        "winograd" => vec![ConvPath::Winograd],
        "winograd4" => vec![ConvPath::Winograd4],
        "im2col" => vec![ConvPath::Im2col],
        "both" => vec![ConvPath::Winograd, ConvPath::Im2col],
        "all" => vec![ConvPath::Winograd, ConvPath::Winograd4, ConvPath::Im2col],
        other => panic!("path {other:?}: winograd, winograd4, im2col, both or all"),
    };
    // Speed does not depend on the weights; DISTS_WEIGHTS=FILE (safetensors) compares the paths'
    // scores on real (or randomly initialised VGG16) weights.
    let weights = match std::env::var_os("DISTS_WEIGHTS") {
        Some(f) => DistsWeights::from_safetensors(&std::fs::read(f).expect("weights file"))
            .expect("DISTS weights"),
        None => DistsWeights::closed_form(),
    };
    let cands: Vec<Array2<f32>> = (0..batch).map(|k| droplet(3.0, 0.1 * k as f64)).collect();
    let refs: Vec<&Array2<f32>> = cands.iter().collect();
    let prepared: Vec<_> = paths
        .iter()
        .map(|&path| {
            let t = Instant::now();
            let p = Dists::new(weights.clone())
                .with_conv_path(path)
                .prepare_dists(&droplet(1.5, 0.0))
                .unwrap();
            println!("{path:?}: prepare {:.3} s", t.elapsed().as_secs_f64());
            (path, p)
        })
        .collect();
    let mut first: Option<Vec<f64>> = None;
    for r in 0..rounds {
        for (path, p) in &prepared {
            let t = Instant::now();
            let single: Vec<f64> = cands.iter().map(|c| p.distance(c).unwrap()).collect();
            let ts = t.elapsed().as_secs_f64() / batch as f64;
            let t = Instant::now();
            let many: Vec<f64> = p
                .distance_many(&refs)
                .into_iter()
                .map(Result::unwrap)
                .collect();
            let tb = t.elapsed().as_secs_f64() / batch as f64;
            let maxdiff = single
                .iter()
                .zip(&many)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            let vs_first = first.get_or_insert_with(|| many.clone());
            let path_diff = vs_first
                .iter()
                .zip(&many)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            println!(
                "round {r} {path:?}: single {ts:.3} s/candidate, batch{batch} {tb:.3} s/candidate \
                 (max |single - batch| {maxdiff:.1e}, max |Δ| to the first path {path_diff:.1e})"
            );
        }
    }
}
