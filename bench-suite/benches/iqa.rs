//! Image-quality metrics per 230×230 pair with a prepared reference (the fitting hot path):
//! the weight-free default `sdists`, SSIM, MS-SSIM, and DISTS with random weights of the right
//! shapes (full VGG16 forward of the candidate; the reference's features are cached).

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_iqa::{Dists, DistsWeights, Metric, MsSsim, PreparedMetric, Sdists, Ssim};
use ndarray::Array2;
use std::hint::black_box;

fn droplet(edge: f64, shift: f64) -> Array2<f32> {
    Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f64 - 115.0).powi(2) + (c as f64 - 115.0 - shift).powi(2)).sqrt();
        let v = 0.15 + 0.7 * 0.5 * (1.0 + ((d - 40.0) / edge).tanh());
        // A deterministic texture so the images are not piecewise smooth.
        (v + 0.01 * ((r * 31 + c * 17) % 13) as f64 / 13.0) as f32
    })
}

fn bench_metrics(c: &mut Criterion) {
    let reference = droplet(1.5, 0.0);
    let candidate = droplet(3.0, 1.0);
    let mut g = c.benchmark_group("iqa_230x230_prepared");
    g.sample_size(20);
    g.measurement_time(std::time::Duration::from_secs(2));
    let metrics: Vec<Box<dyn Metric>> = vec![Box::new(Sdists), Box::new(Ssim), Box::new(MsSsim)];
    for m in &metrics {
        let p = m.prepare(&reference).unwrap();
        g.bench_function(m.name(), |b| {
            b.iter(|| black_box(p.distance(black_box(&candidate)).unwrap()))
        });
    }
    g.finish();
}

fn bench_dists(c: &mut Criterion) {
    // Random-looking closed-form weights of the right shapes (not a perceptual metric).
    let dists = Dists::new(DistsWeights::closed_form());
    let reference = droplet(1.5, 0.0);
    let candidate = droplet(3.0, 1.0);
    let p = dists.prepare_dists(&reference).unwrap();
    let mut g = c.benchmark_group("iqa_230x230_prepared");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(5));
    g.bench_function("dists_closed_form_weights", |b| {
        b.iter(|| black_box(p.distance(black_box(&candidate)).unwrap()))
    });
    g.finish();
    // A generation of 16 candidates in one batched pass; the reported time
    // per element is the time per candidate.
    let cands: Vec<Array2<f32>> = (0..16)
        .map(|k| droplet(3.0, 0.5 + 0.1 * k as f64))
        .collect();
    let refs: Vec<&Array2<f32>> = cands.iter().collect();
    let mut g = c.benchmark_group("iqa_230x230_prepared_batch16");
    g.sample_size(10);
    g.measurement_time(std::time::Duration::from_secs(20));
    g.throughput(criterion::Throughput::Elements(16));
    g.bench_function("dists_closed_form_weights", |b| {
        b.iter(|| black_box(p.distance_many(black_box(&refs))))
    });
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "iqa");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "iqa.end");
}

criterion_group!(
    benches,
    reference,
    bench_metrics,
    bench_dists,
    reference_end
);
criterion_main!(benches);
