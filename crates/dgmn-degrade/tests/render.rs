//! Renderer: equivalence with direct convolution, determinism, noise, errors.

use dgmn_degrade::*;
use dgmn_optics::MotionModel;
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
    // A θ range around 33° (a grid planned narrower across the flight) and all directions.
    let mut grids: Vec<(usize, usize)> = Vec::new();
    for theta in [[25.0, 40.0], [0.0, 180.0]] {
        let ranges = ParamRanges {
            kd: [11, 21],
            gk: [11, 15],
            kv: [5.0, 30.0],
            theta,
            ..ParamRanges::table3()
        };
        let r = Renderer::new(ideal.view(), &ranges, RenderOptions::default()).unwrap();
        grids.push(r.fft_dim());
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
    // Lines at 25°–40° span fewer rows than columns: fewer grid rows than for all angles.
    assert!(
        grids[0].0 < grids[1].0 && grids[0].1 == grids[1].1,
        "{grids:?}"
    );
}

#[test]
fn a_flight_angle_outside_the_planned_range_is_refused_by_name() {
    let ideal = droplet(64, 64);
    let ranges = ParamRanges {
        kv: [5.0, 30.0],
        theta: [85.0, 95.0],
        ..ParamRanges::table3()
    };
    let r = Renderer::new(ideal.view(), &ranges, RenderOptions::default()).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((64, 64));
    let p = DgmnParams {
        kv: 30.0,
        theta: 90.0,
        ..DgmnParams::default()
    };
    r.render(&p, Model::Dgmn, None, &mut s, &mut out).unwrap();
    // Horizontal: 31 columns where the plan holds a few.
    let sideways = DgmnParams { theta: 0.0, ..p };
    let e = r
        .render(&sideways, Model::Dgmn, None, &mut s, &mut out)
        .unwrap_err()
        .to_string();
    assert!(e.contains("theta = 0°") && e.contains("85°–95°"), "{e}");
    // Short enough to fit the planned band at any angle: rendered.
    let short = DgmnParams {
        kv: 1.0,
        ..sideways
    };
    r.render(&short, Model::Dgmn, None, &mut s, &mut out)
        .unwrap();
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

#[test]
fn renders_are_identical_across_threads() {
    let ideal = droplet(80, 80);
    let r = Renderer::new(
        ideal.view(),
        &ParamRanges::table3(),
        RenderOptions::default(),
    )
    .unwrap();
    let space = ParamSpace::table3(Model::Dgmn);
    let xs: Vec<Vec<f64>> = (0..6).map(|i| vec![10.0 + 15.0 * i as f64; 7]).collect();
    let render_all = |xs: &[Vec<f64>]| {
        let mut s = r.scratch();
        xs.iter()
            .map(|x| {
                let p = space.decode(x).unwrap();
                let mut out = Array2::zeros((80, 80));
                r.render(&p, Model::Dgmn, Some(42), &mut s, &mut out)
                    .unwrap();
                out
            })
            .collect::<Vec<_>>()
    };
    let serial = render_all(&xs);
    let (a, b) = std::thread::scope(|sc| {
        let h1 = sc.spawn(|| render_all(&xs[..3]));
        let h2 = sc.spawn(|| render_all(&xs[3..]));
        (h1.join().unwrap(), h2.join().unwrap())
    });
    let parallel: Vec<_> = a.into_iter().chain(b).collect();
    assert_eq!(serial, parallel);
}

#[test]
fn literal_motion_and_spectral_fallback_match_direct() {
    let ideal = droplet(48, 48);
    let ranges = ParamRanges {
        kd: [11, 31],
        gk: [11, 21],
        kv: [5.0, 15.0],
        ..ParamRanges::table3()
    };
    for motion in [MotionModel::Literal, MotionModel::Line] {
        let opts = RenderOptions {
            motion,
            ..RenderOptions::default()
        };
        let r = Renderer::new(ideal.view(), &ranges, opts).unwrap();
        let mut s = r.scratch();
        let mut out = Array2::zeros((48, 48));
        let p = DgmnParams {
            na: 0.08,
            kd: 31,
            ks: 0.4,
            gk: 21,
            gs: 2.2,
            kv: 13.0,
            theta: 88.0,
        };
        r.render(&p, Model::M2, None, &mut s, &mut out).unwrap();
        let direct = convolve_direct(ideal.view(), r.psf(&p, Model::M2).unwrap().view()).unwrap();
        assert!(max_abs_diff(&out, &direct) < 3e-5, "{motion}");
    }
}

#[test]
fn psf_parts_and_sizes() {
    let p = DgmnParams {
        na: 0.1,
        kd: 31,
        ks: 0.5,
        gk: 21,
        gs: 2.0,
        kv: 20.0,
        theta: 0.0,
    };
    let parts = psf_parts(&p, Model::Dgmn, &RenderOptions::default()).unwrap();
    assert_eq!(parts.diffraction.dim(), (31, 31));
    assert_eq!(parts.defocus.dim(), (21, 21));
    let v = parts.motion.unwrap();
    let k = psf(&p, Model::Dgmn, &RenderOptions::default()).unwrap();
    assert_eq!(k.dim().0, 31 + 21 + v.dim().0 - 2);
    assert!((k.sum() - 1.0).abs() < 1e-12);
    let k1 = psf(&p, Model::M1, &RenderOptions::default()).unwrap();
    assert_eq!(k1.dim(), (51, 51));
    // Motion along x stretches the composite along x only.
    let (m, m1) = (k.moments(), k1.moments());
    assert!(
        (m.var_x - m1.var_x - 400.0 / 12.0).abs() < 0.5,
        "{m:?} {m1:?}"
    );
    assert!((m.var_y - m1.var_y).abs() < 0.3);
}

#[test]
fn renderer_bad_inputs() {
    let empty = Array2::<f32>::zeros((0, 10));
    assert!(matches!(
        Renderer::new(
            empty.view(),
            &ParamRanges::table3(),
            RenderOptions::default()
        ),
        Err(DegradeError::EmptyImage { .. })
    ));
    let mut nan = droplet(20, 20);
    nan[[2, 3]] = f32::NAN;
    assert!(Renderer::new(nan.view(), &ParamRanges::table3(), RenderOptions::default()).is_err());
    let ideal = droplet(30, 30);
    let small = ParamRanges {
        kd: [11, 21],
        gk: [21, 31],
        ..ParamRanges::table3()
    };
    let r = Renderer::new(ideal.view(), &small, RenderOptions::default()).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((30, 30));
    let p = DgmnParams {
        kd: 51,
        ..DgmnParams::default()
    };
    assert!(matches!(
        r.render(&p, Model::M1, None, &mut s, &mut out),
        Err(DegradeError::KernelTooLarge { name: "kd", .. })
    ));
    let p = DgmnParams {
        kd: 21,
        gk: 31,
        na: f64::NAN,
        ..DgmnParams::default()
    };
    assert!(matches!(
        r.render(&p, Model::M1, None, &mut s, &mut out),
        Err(DegradeError::InvalidParam { name: "na", .. })
    ));
    let p = DgmnParams {
        kd: 21,
        gk: 31,
        ..DgmnParams::default()
    };
    let mut wrong = Array2::zeros((30, 31));
    assert!(r.render(&p, Model::M1, None, &mut s, &mut wrong).is_err());
    let other = Renderer::new(droplet(40, 40).view(), &small, RenderOptions::default()).unwrap();
    let mut s2 = other.scratch();
    assert!(r.render(&p, Model::M1, None, &mut s2, &mut out).is_err());
    let bad_opts = RenderOptions {
        sigma_min: 0.1,
        sigma_max: 0.01,
        ..RenderOptions::default()
    };
    assert!(Renderer::new(ideal.view(), &small, bad_opts).is_err());
    // The one-off helper plans exactly for its parameters.
    let d = degrade(
        ideal.view(),
        &p,
        Model::Dgmn,
        &RenderOptions::default(),
        Some(1),
    )
    .unwrap();
    assert_eq!(d.dim(), (30, 30));
}
