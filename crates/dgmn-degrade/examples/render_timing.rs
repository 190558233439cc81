//! Robust timing of one render and its stages (minimum and median over
//! repeated runs, so that other processes on a shared machine disturb it
//! less than a mean would). `cargo run --release -p dgmn-degrade --example
//! render_timing`.

use dgmn_degrade::{DgmnParams, Model, NoiseModel, ParamRanges, RenderOptions, Renderer};
use dgmn_optics::{AiryOptions, MotionModel, fill_airy, fill_motion, motion_kernel_size};
use ndarray::Array2;
use std::time::Instant;

fn stats(mut f: impl FnMut(), reps: usize) -> (f64, f64) {
    let mut t: Vec<f64> = (0..reps)
        .map(|_| {
            let s = Instant::now();
            f();
            s.elapsed().as_secs_f64() * 1e3
        })
        .collect();
    t.sort_by(f64::total_cmp);
    (t[0], t[reps / 2])
}

fn main() {
    let img = Array2::from_shape_fn((230, 230), |(i, j)| {
        let (y, x) = (i as f32 - 100.0, j as f32 - 115.0);
        if (x * x + y * y).sqrt() < 40.0 {
            0.12
        } else {
            0.92
        }
    });
    let r = Renderer::new(img.view(), &ParamRanges::table3(), RenderOptions::default()).unwrap();
    println!("FFT grid {:?}", r.fft_dim());
    let mut s = r.scratch();
    let mut out = Array2::zeros((230, 230));
    let worst = DgmnParams {
        na: 0.151,
        kd: 131,
        ks: 1.0,
        gk: 121,
        gs: 10.0,
        kv: 50.0,
        theta: 90.0,
    };
    let mid = DgmnParams::default();
    let reps = 200;
    let row = |name: &str, (min, med): (f64, f64)| {
        println!("{name:<42} min {min:7.3} ms  median {med:7.3} ms")
    };
    row(
        "dgmn render, worst (CRN seed)",
        stats(
            || {
                r.render(&worst, Model::Dgmn, Some(1), &mut s, &mut out)
                    .unwrap()
            },
            reps,
        ),
    );
    let mut seed = 0;
    row(
        "dgmn render, worst (new seed each)",
        stats(
            || {
                seed += 1;
                r.render(&worst, Model::Dgmn, Some(seed), &mut s, &mut out)
                    .unwrap()
            },
            reps,
        ),
    );
    row(
        "dgmn render, Table-3 centre (CRN)",
        stats(
            || {
                r.render(&mid, Model::Dgmn, Some(1), &mut s, &mut out)
                    .unwrap()
            },
            reps,
        ),
    );
    row(
        "m1 render, worst (CRN)",
        stats(
            || {
                r.render(&worst, Model::M1, Some(1), &mut s, &mut out)
                    .unwrap()
            },
            reps,
        ),
    );
    row(
        "blur only, worst",
        stats(
            || r.blur_into(&worst, Model::Dgmn, &mut s, &mut out).unwrap(),
            reps,
        ),
    );
    let mut a = Array2::zeros((131, 131));
    let o = AiryOptions::default();
    row(
        "  airy kernel 131 (auto supersampling)",
        stats(|| fill_airy(a.view_mut(), 0.151, 1.0, &o).unwrap(), reps),
    );
    let n = motion_kernel_size(50.0, 90.0, MotionModel::Line).unwrap();
    let mut m = Array2::zeros((n, n));
    row(
        "  motion kernel 50",
        stats(
            || fill_motion(m.view_mut(), 50.0, 90.0, MotionModel::Line).unwrap(),
            reps,
        ),
    );
    let base = out.clone();
    let nm = NoiseModel::paper_adaptive();
    row(
        "  noise eq.1 incl. drawing normals",
        stats(
            || {
                out.assign(&base);
                nm.apply(out.view_mut(), 5).unwrap()
            },
            reps,
        ),
    );
}
