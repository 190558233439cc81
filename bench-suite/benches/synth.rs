//! `dgmn synth`: the cost of one 230×230 sample pair, split into its stages
//! (planning, ideal rendering, degradation, PNG encoding of both images),
//! and of building a per-thread generator (FFT plans), for a typical fit
//! (kd = gk = 31, kv = 40, jitter 0.1), for `configs/params_example.toml`
//! (the throughput target's setting: `dgmn synth --params
//! configs/params_example.toml`, jitter 0.1) and for the whole Table 3 box
//! (jitter 1: the largest kernels, the largest FFT grid).

use criterion::{Criterion, criterion_group, criterion_main};
use dgmn_degrade::noise::fill_standard_normals;
use dgmn_degrade::{DgmnParams, Model, NoiseModel, ParamRanges, RenderOptions, Renderer};
use dgmn_io::BitDepth;
use dgmn_synth::{Centre, Generator, Planner, SynthConfig};
use ndarray::Array2;
use std::hint::black_box;
use std::time::Duration;

fn typical() -> DgmnParams {
    DgmnParams {
        na: 0.1,
        kd: 31,
        ks: 0.5,
        gk: 31,
        gs: 3.0,
        kv: 40.0,
        theta: 90.0,
    }
}

/// `configs/params_example.toml`, read from the repository.
fn params_example() -> DgmnParams {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/params_example.toml"
    );
    let text = std::fs::read_to_string(path).expect("configs/params_example.toml");
    dgmn_synth::parse_params(&text)
        .expect("valid parameter file")
        .params
}

fn planner(params: DgmnParams, jitter: f64) -> Planner {
    let mut c = SynthConfig::new(vec![Centre::new("bench", params)]);
    c.jitter = jitter;
    c.count = 1_000_000;
    Planner::new(c).expect("valid config")
}

fn bench(c: &mut Criterion) {
    for (label, params, jitter) in [
        ("typical", typical(), 0.1),
        ("params_example", params_example(), 0.1),
        ("table3_box", typical(), 1.0),
    ] {
        let p = planner(params, jitter);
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
        let sharp = g.render_sharp(&plan).unwrap().clone();
        group.bench_function("degrade", |b| {
            b.iter(|| black_box(g.render_degraded(&plan).unwrap().sum()))
        });
        // The degradation's parts, on a renderer planned as the generator's: the ideal's
        // spectrum (one forward FFT), the blur (kernels, their spectra, product, inverse FFT)
        // and the noise (standard normals + eq. 1).
        let (kd, gk, kv) = p.max_kernels();
        let ranges = ParamRanges {
            kd: [1, kd],
            gk: [1, gk],
            kv: [0.0, kv],
            theta: p.theta_range(),
            ..ParamRanges::table3()
        };
        let mut r = Renderer::planned(230, 230, &ranges, RenderOptions::default()).unwrap();
        assert_eq!(r.fft_dim(), g.fft_dim(), "planned as the generator");
        let mut scratch = r.scratch();
        let mut img = Array2::<f32>::zeros((230, 230));
        group.bench_function("degrade_set_ideal", |b| {
            b.iter(|| r.set_ideal(black_box(sharp.view()), &mut scratch).unwrap())
        });
        group.bench_function("degrade_blur", |b| {
            b.iter(|| {
                r.blur_into(black_box(&plan.params), Model::Dgmn, &mut scratch, &mut img)
                    .unwrap()
            })
        });
        let blurred = img.clone();
        let noise = NoiseModel::paper_adaptive();
        let mut z = Array2::<f32>::zeros((230, 230));
        let mut seed = 0u64;
        group.bench_function("degrade_noise", |b| {
            b.iter(|| {
                seed += 1;
                img.assign(&blurred);
                fill_standard_normals(z.view_mut(), black_box(seed));
                noise.apply_with_normals(img.view_mut(), z.view()).unwrap()
            })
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

/// A camera scene's sharp image (`dgmn_droplet::SharpScene`, what `dgmn synth --camera`
/// renders per sample): a 230×230 frame window with a cubic backlight, a drop with the spot
/// model, a satellite and a ligament of 12 round cones, and a rim ring; beside it, in the same
/// run, the procedural ideal of `params_example` (the `synth_params_example/ideal` path).
fn camera_scene(c: &mut Criterion) {
    use dgmn_droplet::{BacklightSpec, Body, Ellipse, SharpScene, SpotModel};
    let mut coefficients = vec![1.0];
    coefficients.extend([
        0.05, -0.03, 0.01, 0.004, -0.002, 0.001, 0.0005, -0.0003, 0.0002,
    ]);
    let scene = SharpScene {
        height: 230,
        width: 230,
        backlight: BacklightSpec {
            level: 0.58,
            origin: (115.0, 115.0),
            degree: 3,
            coefficients,
        },
        transmission: 0.055,
        bodies: vec![
            Body::Ellipse {
                ellipse: Ellipse {
                    cx: 120.0,
                    cy: 112.0,
                    a: 60.0,
                    b: 52.0,
                    angle_deg: 80.0,
                },
                spot: true,
            },
            Body::Ellipse {
                ellipse: Ellipse {
                    cx: 30.0,
                    cy: 110.0,
                    a: 9.0,
                    b: 8.0,
                    angle_deg: 0.0,
                },
                spot: true,
            },
            Body::Chain {
                points: (0..13)
                    .map(|k| {
                        (
                            f64::from(k) * 5.0,
                            150.0 + f64::from(k % 3),
                            3.0 + f64::from(k % 2),
                        )
                    })
                    .collect(),
            },
        ],
        spot: Some(SpotModel {
            ratio_major: 0.25,
            ratio_minor: 0.24,
            offset_x: 0.02,
            offset_y: -0.03,
            level: 1.7,
            shape: 3.0,
        }),
        rim: vec![(0.5, 0.0), (2.0, 0.06), (4.0, 0.02), (6.0, 0.0)],
        inner_rim: Vec::new(),
        nozzle: None,
    };
    // The same scene with a nozzle across its left third (a whole frame's record).
    let with_nozzle = SharpScene {
        nozzle: Some(dgmn_droplet::Nozzle {
            x: 20.0,
            y: 115.0,
            normal_deg: 2.0,
            profile: (0..=28)
                .map(|k| {
                    let d = -128.0 + 8.0 * k as f32;
                    (d, (0.5 + d / 120.0).clamp(0.15, 1.0))
                })
                .collect(),
        }),
        ..scene.clone()
    };
    let mut out = Array2::zeros((230, 230));
    let p = planner(params_example(), 0.1);
    let mut g = Generator::new(&p).expect("generator");
    let plan = p.plan(3).unwrap();
    let mut group = c.benchmark_group("sharp_scene_230");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_millis(500));
    group.bench_function("camera_scene", |b| {
        b.iter(|| {
            scene.render_into(&mut out).unwrap();
            black_box(out[[115, 115]])
        })
    });
    group.bench_function("camera_scene_with_nozzle", |b| {
        b.iter(|| {
            with_nozzle.render_into(&mut out).unwrap();
            black_box(out[[115, 115]])
        })
    });
    group.bench_function("procedural_ideal", |b| {
        b.iter(|| black_box(g.render_sharp(&plan).unwrap()[[115, 115]]))
    });
    group.finish();
}

criterion_group!(benches, reference, bench, camera_scene, reference_end);
criterion_main!(benches);
