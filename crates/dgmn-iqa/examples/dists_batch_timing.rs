//! Side-by-side timing of DISTS per candidate: 16 single forwards against one
//! batched pass of the same 16 candidates, alternated so both see the same
//! machine load: `cargo run --release -p dgmn-iqa --example dists_batch_timing
//! [rounds] [batch]`. Closed-form weights (speed does not depend on them).

use dgmn_iqa::{Dists, DistsWeights, PreparedMetric};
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
    let p = Dists::new(DistsWeights::closed_form())
        .prepare_dists(&droplet(1.5, 0.0))
        .unwrap();
    let cands: Vec<Array2<f32>> = (0..batch).map(|k| droplet(3.0, 0.1 * k as f64)).collect();
    let refs: Vec<&Array2<f32>> = cands.iter().collect();
    for r in 0..rounds {
        let t = Instant::now();
        let single: Vec<f64> = cands.iter().map(|c| p.distance(c).unwrap()).collect();
        let ts = t.elapsed().as_secs_f64() / batch as f64;
        let t = Instant::now();
        let many = p.distance_many(&refs);
        let tb = t.elapsed().as_secs_f64() / batch as f64;
        let maxdiff = single
            .iter()
            .zip(&many)
            .map(|(a, b)| (a - b.as_ref().unwrap()).abs())
            .fold(0.0, f64::max);
        println!(
            "round {r}: single {ts:.3} s/candidate, batch{batch} {tb:.3} s/candidate (max |diff| {maxdiff:.1e})"
        );
    }
}
