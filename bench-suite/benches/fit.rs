//! A whole `dgmn fit` of one 230×230 photograph with the defaults, through the library
//! (`dgmn_fit::prepare` + `dgmn_fit::run`: measuring the camera, both passes, and whatever the
//! defaults add after them), on the fixture X1. What `cargo xtask bench --compare` uses to show
//! fit-time changes across commits; the file's I/O is outside the timed loop.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_fit::{FitInput, FitSettings};
use dgmn_optim::NoObserver;

fn fixture() -> FitInput {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../fixtures/droplets/X1.png");
    FitInput {
        real: dgmn_io::read_gray(path).expect("fixtures/droplets/X1.png"),
        ideal: None,
        real_name: "X1.png".into(),
        ideal_name: None,
        jpeg: None,
    }
}

fn bench(c: &mut Criterion) {
    let input = fixture();
    let settings = FitSettings::default();
    let mut g = c.benchmark_group("fit_230");
    g.sample_size(10)
        .measurement_time(Duration::from_secs(12))
        .warm_up_time(Duration::from_secs(1));
    g.bench_function("x1_defaults", |b| {
        b.iter(|| {
            let mut prep = dgmn_fit::prepare(&input, &settings, None).unwrap();
            black_box(dgmn_fit::run(&mut prep, &mut NoObserver).unwrap().score)
        });
    });
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its benches.
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "fit");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "fit.end");
}

criterion_group!(benches, reference, bench, reference_end);
criterion_main!(benches);
