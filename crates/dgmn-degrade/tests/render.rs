//! Renderer: equivalence with direct convolution, determinism, noise, errors.

use dgmn_degrade::*;
use dgmn_optics::convolve_direct;
use ndarray::Array2;

/// A dark disc on a bright background.
fn droplet(h: usize, w: usize) -> Array2<f32> {
    Array2::from_shape_fn((h, w), |(i, j)| {
        let (y, x) = (i as f32 - h as f32 * 0.45, j as f32 - w as f32 * 0.55);
        if (x * x + y * y).sqrt() < h as f32 * 0.2 {
            0.15
        } else {
            0.9
        }
    })
}

fn max_abs_diff(a: &Array2<f32>, b: &Array2<f32>) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f32::max)
}

#[test]
fn noise_free_render_equals_direct_convolution_with_composite_psf() {
    let ideal = droplet(40, 36);
    let ranges = ParamRanges {
        kd: [11, 21],
        gk: [11, 15],
        kv: [5.0, 9.0],
        ..ParamRanges::table3()
    };
    let r = Renderer::new(ideal.view(), &ranges, RenderOptions::default()).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((40, 36));
    for model in Model::ALL {
        let p = DgmnParams {
            na: 0.1,
            kd: 15,
            ks: 0.3,
            gk: 13,
            gs: 1.7,
            kv: 7.5,
            theta: 33.0,
        };
        r.render(&p, model, None, &mut s, &mut out).unwrap();
        let psf = r.psf(&p, model).unwrap();
        let direct = convolve_direct(ideal.view(), psf.view()).unwrap();
        let d = max_abs_diff(&out, &direct);
        assert!(d < 3e-5, "{model}: max diff {d}");
    }
}

#[test]
fn seeded_render_is_deterministic_and_seed_dependent() {
    let ideal = droplet(64, 64);
    let r = Renderer::new(
        ideal.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let mut s1 = r.scratch();
    let mut s2 = r.scratch();
    let p = DgmnParams::default();
    let (mut a, mut b, mut c) = (
        Array2::zeros((64, 64)),
        Array2::zeros((64, 64)),
        Array2::zeros((64, 64)),
    );
    r.render(&p, Model::Dgmn, Some(7), &mut s1, &mut a).unwrap();
    r.render(&p, Model::M1, Some(8), &mut s1, &mut c).unwrap();
    r.render(&p, Model::Dgmn, Some(7), &mut s2, &mut b).unwrap();
    assert_eq!(a, b);
    r.render(&p, Model::Dgmn, Some(8), &mut s2, &mut c).unwrap();
    assert_ne!(a, c);
    assert!(a.iter().all(|v| (0.0..=1.0).contains(v)));
}
