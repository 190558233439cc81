//! Image I/O and ideal droplets at 230×230: PNG encoding (8/16-bit, sharp ideal and noisy
//! degraded-like images, each deflate strategy), rendering of generated ideals, random
//! droplet specs, and `ideal_from_real`.

use std::hint::black_box;
use std::time::Duration;

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_droplet::{
    BrightSpot, DropletSpec, RandomDropletConfig, SegmentOptions, Shape, gaussian_smooth,
    ideal_from_real, render_ideal, render_ideal_into,
};
use dgmn_io::{BitDepth, PngCompression, encode_png_with};
use ndarray::Array2;

/// A sharp ideal and a degraded-looking image (blurred edge plus noise of σ ≈ 0.02, the
/// middle of DGMN's 0.009–0.031).
fn images() -> (Array2<f32>, Array2<f32>) {
    let sharp = render_ideal(&DropletSpec::new(Shape::Tail, 230, 230, 80.0)).unwrap();
    let blurred = gaussian_smooth(&sharp, 4.0);
    let mut state = 0x853C_49E6_748F_EA9Bu64;
    let noisy = blurred.mapv(|v| {
        let mut s = 0.0f32;
        for _ in 0..4 {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            s += (state >> 40) as f32 / (1u64 << 24) as f32;
        }
        (v + (s - 2.0) * 1.73 * 0.02).clamp(0.0, 1.0)
    });
    (sharp, noisy)
}

fn bench(c: &mut Criterion) {
    let (sharp, noisy) = images();
    let mut g = c.benchmark_group("encode_png_230");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(300));
    let (mut samples, mut out) = (Vec::new(), Vec::new());
    for (iname, img) in [("sharp", &sharp), ("noisy", &noisy)] {
        for (dname, depth) in [("8bit", BitDepth::Eight), ("16bit", BitDepth::Sixteen)] {
            for (cname, comp) in [
                ("auto", PngCompression::Auto),
                ("fast", PngCompression::Fast),
                ("stored", PngCompression::Stored),
            ] {
                encode_png_with(img, depth, comp, &mut samples, &mut out).unwrap();
                eprintln!("encode_png {iname} {dname} {cname}: {} bytes", out.len());
                g.bench_function(format!("{iname}_{dname}_{cname}"), |b| {
                    b.iter(|| {
                        encode_png_with(black_box(img), depth, comp, &mut samples, &mut out)
                            .unwrap();
                        black_box(out.len())
                    })
                });
            }
        }
    }
    g.finish();

    let mut g = c.benchmark_group("droplet_230");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(2))
        .warm_up_time(Duration::from_millis(300));
    let mut buf = Array2::<f32>::zeros((230, 230));
    for shape in Shape::ALL {
        let spec = DropletSpec::new(shape, 230, 230, 80.0);
        g.bench_function(format!("render_ideal_into_{shape}"), |b| {
            b.iter(|| render_ideal_into(black_box(&spec), &mut buf).unwrap())
        });
    }
    let spec = DropletSpec::new(Shape::Round, 230, 230, 80.0);
    g.bench_function("render_ideal_alloc_round", |b| {
        b.iter(|| render_ideal(black_box(&spec)).unwrap())
    });
    let cfg = RandomDropletConfig::default();
    let mut i = 0u64;
    g.bench_function("random_spec_plus_render", |b| {
        b.iter(|| {
            i += 1;
            let s = DropletSpec::random(7, i, &cfg).unwrap();
            render_ideal_into(&s, &mut buf).unwrap();
        })
    });
    let mut with_spot = DropletSpec::new(Shape::Round, 230, 230, 100.0);
    with_spot.spot = Some(BrightSpot {
        diameter_ratio: 0.3,
        level: 0.95,
    });
    let photo_like = gaussian_smooth(&render_ideal(&with_spot).unwrap(), 3.0);
    let opts = SegmentOptions::default();
    g.bench_function("ideal_from_real", |b| {
        b.iter(|| ideal_from_real(black_box(&photo_like), &opts).unwrap())
    });
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "io");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "io.end");
}

criterion_group!(benches, reference, bench, reference_end);
criterion_main!(benches);
