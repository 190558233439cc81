//! One DGMN forward pass on a 230×230 image with the largest Table-3
//! kernels (k_d = 131, G_k = 121, k_v = 50), split into kernel building,
//! convolution and noise.

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_degrade::{DgmnParams, Model, NoiseModel, ParamRanges, RenderOptions, Renderer};
use dgmn_optics::{
    AiryOptions, DefocusMixture, FftConvolver, MotionModel, airy_kernel_with, defocus_kernel,
    fill_airy, fill_motion, motion_kernel_size,
};
use ndarray::Array2;
use std::hint::black_box;
use std::time::Duration;

fn ideal() -> Array2<f32> {
    Array2::from_shape_fn((230, 230), |(i, j)| {
        let (y, x) = (i as f32 - 100.0, j as f32 - 115.0);
        if (x * x + y * y).sqrt() < 40.0 {
            0.12
        } else {
            0.92
        }
    })
}

/// Largest kernels; NA·k_s = 0.151 is the smallest Airy core (most supersampling).
fn worst_params() -> DgmnParams {
    DgmnParams {
        na: 0.151,
        kd: 131,
        ks: 1.0,
        gk: 121,
        gs: 10.0,
        kv: 50.0,
        theta: 90.0,
    }
}

fn bench(c: &mut Criterion) {
    let img = ideal();
    let r = Renderer::new(img.view(), &ParamRanges::table3(), RenderOptions::default()).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((230, 230));
    let p = worst_params();
    let mut g = c.benchmark_group("degrade");
    g.sample_size(20)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));

    g.bench_function("dgmn_forward_230_worst", |b| {
        b.iter(|| {
            r.render(black_box(&p), Model::Dgmn, Some(1), &mut s, &mut out)
                .unwrap()
        })
    });
    let mid = DgmnParams::default();
    g.bench_function("dgmn_forward_230_mid", |b| {
        b.iter(|| {
            r.render(black_box(&mid), Model::Dgmn, Some(1), &mut s, &mut out)
                .unwrap()
        })
    });
    g.bench_function("m1_forward_230_worst", |b| {
        b.iter(|| {
            r.render(black_box(&p), Model::M1, Some(1), &mut s, &mut out)
                .unwrap()
        })
    });
    g.bench_function("blur_only_230_worst", |b| {
        b.iter(|| {
            r.blur_into(black_box(&p), Model::Dgmn, &mut s, &mut out)
                .unwrap()
        })
    });

    // Kernel building alone (into reused buffers, as the renderer does).
    let opts = AiryOptions::default();
    let mut airy = Array2::zeros((131, 131));
    g.bench_function("kernel_airy_131", |b| {
        b.iter(|| fill_airy(airy.view_mut(), black_box(0.151), 1.0, &opts).unwrap())
    });
    let n = motion_kernel_size(50.0, 90.0, MotionModel::Line).unwrap();
    let mut mot = Array2::zeros((n, n));
    g.bench_function("kernel_motion_50", |b| {
        b.iter(|| fill_motion(mot.view_mut(), black_box(50.0), 90.0, MotionModel::Line).unwrap())
    });

    // Convolution alone: kernel spectrum + product + inverse on the planned grid.
    let conv = FftConvolver::new(230, 230, 131 + 121 + n - 2, 131 + 121 + n - 2).unwrap();
    let mut work = conv.new_work();
    let mut si = conv.new_spectrum();
    let mut sk = conv.new_spectrum();
    let mut sp = conv.new_spectrum();
    conv.image_spectrum(img.view(), &mut work, &mut si).unwrap();
    let kd = airy_kernel_with(0.151, 131, 1.0, &opts).unwrap();
    g.bench_function("conv_kernel_spectrum_131", |b| {
        b.iter(|| conv.kernel_spectrum(kd.view(), &mut work, &mut sk).unwrap())
    });
    g.bench_function("conv_product_and_inverse", |b| {
        b.iter(|| {
            sp.assign_product(&si, &sk).unwrap();
            conv.inverse(&mut sp, &mut work, out.view_mut()).unwrap()
        })
    });
    let _ = defocus_kernel(121, 10.0, &DefocusMixture::default()).unwrap();

    // Noise alone.
    let noise = NoiseModel::paper_adaptive();
    let base = out.clone();
    g.bench_function("noise_eq1_230", |b| {
        b.iter(|| {
            out.assign(&base);
            noise.apply(out.view_mut(), black_box(3)).unwrap()
        })
    });
    g.finish();
}

/// The fixed reference workload, measured in this binary before and after its
/// benches (`cargo xtask bench` reports every bench also as a ratio to it).
fn reference(c: &mut Criterion) {
    bench_suite::bench_reference(c, "degrade");
}

fn reference_end(c: &mut Criterion) {
    bench_suite::bench_reference(c, "degrade.end");
}

criterion_group!(benches, reference, bench, reference_end);
criterion_main!(benches);
