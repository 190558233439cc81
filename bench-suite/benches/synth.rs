//! `dgmn synth`: the cost of one 230×230 sample pair, split into its stages
//! (planning, ideal rendering, degradation, PNG encoding of both images),
//! and of building a per-thread generator (FFT plans), for a typical fit
//! (kd = gk = 31, kv = 40, jitter 0.1) and for the whole Table 3 box
//! (jitter 1: the largest kernels, the largest FFT grid).

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_degrade::DgmnParams;
use dgmn_io::BitDepth;
use dgmn_synth::{Centre, Generator, Planner, SynthConfig};
use std::hint::black_box;
use std::time::Duration;

fn planner(jitter: f64) -> Planner {
    let mut c = SynthConfig::new(vec![Centre::new(
        "bench",
        DgmnParams {
            na: 0.1,
            kd: 31,
            ks: 0.5,
            gk: 31,
            gs: 3.0,
            kv: 40.0,
            theta: 90.0,
        },
    )]);
    c.jitter = jitter;
    c.count = 1_000_000;
    Planner::new(c).expect("valid config")
}

fn bench(c: &mut Criterion) {
    for (label, jitter) in [("typical", 0.1), ("table3_box", 1.0)] {
        let p = planner(jitter);
        let mut g = Generator::new(&p).expect("generator");
        let mut group = c.benchmark_group(format!("synth_{label}"));
        group
            .sample_size(20)
            .measurement_time(Duration::from_secs(3))
            .warm_up_time(Duration::from_millis(500));
        eprintln!("synth_{label}: FFT grid {:?}", g.fft_dim());
        let mut i = 0u64;
        group.bench_function("plan", |b| {
            b.iter(|| {
                i = (i + 1) % 1_000_000;
                black_box(p.plan(i).unwrap())
            })
        });
        let plan = p.plan(3).unwrap();
        group.bench_function("ideal", |b| {
            b.iter(|| black_box(g.render_sharp(&plan).unwrap().sum()))
        });
        g.render_sharp(&plan).unwrap();
        group.bench_function("degrade", |b| {
            b.iter(|| black_box(g.render_degraded(&plan).unwrap().sum()))
        });
        let (sharp, degraded) = g.generate(&plan).unwrap();
        let (sharp, degraded) = (sharp.clone(), degraded.clone());
        let (mut samples, mut out) = (Vec::new(), Vec::new());
        group.bench_function("png16_both", |b| {
            b.iter(|| {
                dgmn_io::encode_png_into(&sharp, BitDepth::Sixteen, &mut samples, &mut out)
                    .unwrap();
                let n = out.len();
                dgmn_io::encode_png_into(&degraded, BitDepth::Sixteen, &mut samples, &mut out)
                    .unwrap();
                black_box(n + out.len())
            })
        });
        let mut j = 0u64;
        group.bench_function("sample_total", |b| {
            b.iter(|| {
                j = (j + 1) % 1_000_000;
                let plan = p.plan(j).unwrap();
                let (s, d) = g.generate(&plan).unwrap();
                dgmn_io::encode_png_into(s, BitDepth::Sixteen, &mut samples, &mut out).unwrap();
                let n = out.len();
                dgmn_io::encode_png_into(d, BitDepth::Sixteen, &mut samples, &mut out).unwrap();
                black_box(n + out.len())
            })
        });
        group.bench_function("generator_new", |b| {
            b.iter(|| black_box(Generator::new(&p).unwrap().fft_dim()))
        });
        group.finish();
    }
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "synth");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "synth.end");
}

criterion_group!(benches, reference, bench, reference_end);
criterion_main!(benches);
