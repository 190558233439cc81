//! The product's fit setup on photographs whose camera is known: a render of a droplet with a
//! known blur, flight direction, backlight and Poisson–Gaussian noise. The measured noise, the
//! camera ranges and the fit must follow that camera; bad photographs are clear errors.

use dgmn_degrade::{DgmnParams, Model, NoiseModel, RenderOptions, Renderer};
use dgmn_fit::{FitInput, FitSettings, NoiseSetting, RangesName, RangesSetting};
use dgmn_optim::NoObserver;
use ndarray::Array2;

const N: usize = 160;

fn scene() -> Array2<f32> {
    Array2::from_shape_fn((N, N), |(r, c)| {
        let (u, v) = ((c as f64 - 79.5) / 80.0, (r as f64 - 79.5) / 80.0);
        let b = 0.6 + 0.05 * u + 0.03 * v;
        let d = ((r as f64 - 82.0).powi(2) + (c as f64 - 76.0).powi(2)).sqrt();
        (b * if d < 30.0 { 0.05 } else { 1.0 }) as f32
    })
}

const TRUTH: DgmnParams = DgmnParams {
    na: 0.2,
    kd: 5,
    ks: 2.0,
    gk: 15,
    gs: 1.2,
    kv: 9.0,
    theta: 30.0,
};
const A: f64 = 1.5e-4;
const B: f64 = 4e-6;

fn photo(seed: u64) -> Array2<f32> {
    let options = RenderOptions {
        noise: Some(NoiseModel::PoissonGaussian { a: A, b: B }),
        ..RenderOptions::default()
    };
    let ranges = dgmn_degrade::ParamRanges::table3().including(&TRUTH);
    let r = Renderer::new(scene().view(), &ranges, options).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((N, N));
    r.render(&TRUTH, Model::Dgmn, Some(seed), &mut s, &mut out)
        .unwrap();
    out
}

fn input(real: Array2<f32>) -> FitInput {
    FitInput {
        real,
        ideal: None,
        real_name: "test photo".into(),
        ideal_name: None,
        jpeg: None,
    }
}

#[test]
fn the_setup_follows_the_camera() {
    let prep = dgmn_fit::prepare(&input(photo(11)), &FitSettings::default(), None).unwrap();
    // Noise: the measured Poisson–Gaussian law within 10 % at the droplet's and the
    // backlight's level.
    match prep.noise {
        NoiseModel::PoissonGaussian { a, b } => {
            for i in [0.05f64, 0.6] {
                let (got, want) = ((a * i + b).sqrt(), (A * i + B).sqrt());
                assert!((got / want - 1.0).abs() < 0.1, "σ({i}) {got} vs {want}");
            }
        }
        other => panic!("{other:?}"),
    }
    // Ranges contain the truth; θ spans the half-circle around the measured direction.
    let r = prep.ranges;
    assert!(r.check(&TRUTH, Model::Dgmn).is_ok(), "{r:?}");
    assert_eq!(r.theta[1] - r.theta[0], 180.0);
    let blur = prep.camera.blur().expect("a blur ellipse");
    let d = (blur.direction_deg - 30.0).rem_euclid(180.0);
    assert!(d.min(180.0 - d) < 15.0, "direction {}", blur.direction_deg);
    // The scene: a backlight field, not one level.
    let scene = prep.scene.as_ref().unwrap();
    assert!(scene.backlight.unevenness() > 0.05);
}

#[test]
fn a_fit_matches_the_camera_better_than_the_paper_protocol() {
    let real = photo(12);
    let settings = FitSettings {
        agents: 10,
        iters: 15,
        ..FitSettings::default()
    };
    let mut prep = dgmn_fit::prepare(&input(real.clone()), &settings, None).unwrap();
    let res = dgmn_fit::run(&mut prep, &mut NoObserver).unwrap();
    let out = dgmn_fit::build_outputs(&prep, &res).unwrap();
    let r = out.realism.expect("realism");
    assert!(
        (0.8..1.25).contains(&r.noise_ratio),
        "noise {}",
        r.noise_ratio
    );
    assert!(
        (0.8..1.25).contains(&r.edge_width_ratio),
        "edge {}",
        r.edge_width_ratio
    );
    // The paper's protocol on the same photograph: Table 3 forces a blur far wider than this
    // camera's and the paper's noise.
    let paper = FitSettings {
        agents: 10,
        iters: 15,
        ..FitSettings::paper()
    };
    let mut pp = dgmn_fit::prepare(&input(real), &paper, None).unwrap();
    let pr = dgmn_fit::run(&mut pp, &mut NoObserver).unwrap();
    let po = dgmn_fit::build_outputs(&pp, &pr).unwrap();
    let p = po.realism.unwrap();
    assert!(
        r.lowpass_error < p.lowpass_error,
        "camera {} vs paper {}",
        r.lowpass_error,
        p.lowpass_error
    );
    assert!(
        p.edge_width_ratio > 1.25,
        "paper edge ratio {}",
        p.edge_width_ratio
    );
    // Every file is there; params.toml records the noise the fit used.
    let names: Vec<&str> = out.files.iter().map(|f| f.0.as_str()).collect();
    for f in [
        "params.toml",
        "fit.toml",
        "report.json",
        "realism.json",
        "realism.png",
    ] {
        assert!(names.contains(&f), "{f}");
    }
    let params = &out.files.iter().find(|f| f.0 == "params.toml").unwrap().1;
    let pf = dgmn_degrade::ParamsFile::from_toml_str(std::str::from_utf8(params).unwrap()).unwrap();
    assert_eq!(pf.noise, Some(prep.noise));
    assert_eq!(pf.ranges, Some(prep.ranges));
}

#[test]
fn bad_photographs_are_clear_errors() {
    let s = FitSettings::default();
    let check = |img: Array2<f32>, needle: &str| {
        let e = dgmn_fit::prepare(&input(img), &s, None)
            .err()
            .unwrap_or_else(|| panic!("accepted ({needle})"))
            .to_string();
        assert!(e.contains(needle), "{needle}: {e}");
    };
    check(Array2::from_elem((N, N), 0.6), "flat");
    check(photo(3).mapv(|v| 1.0 - v), "invert");
    check(Array2::from_elem((8, 8), 0.6), "16×16");
    let mut nan = photo(4);
    nan[[5, 6]] = f32::NAN;
    check(nan, "non-finite");
    // With the paper's ranges and noise a photograph needs no measurement, only a droplet.
    let paper = FitSettings {
        ranges: RangesSetting::Named(RangesName::Paper),
        noise: NoiseSetting::Named(dgmn_fit::NoiseChoice::Paper),
        ..FitSettings::default()
    };
    assert!(dgmn_fit::prepare(&input(photo(5)), &paper, None).is_ok());
}

/// A JPEG photograph of a known sensor: the sensor noise `(A, B)` coded with the IJG table of
/// quality 75 on the file's own block grid.
fn jpeg_photo(seed: u64, table: &[u16]) -> Array2<f32> {
    let options = RenderOptions {
        noise: Some(NoiseModel::PoissonGaussian { a: A, b: B }),
        texture: dgmn_degrade::NoiseTexture::Jpeg {
            table: table.to_vec(),
            grid_offset: [0, 0],
            pre_kernel: Vec::new(),
        },
        ..RenderOptions::default()
    };
    let ranges = dgmn_degrade::ParamRanges::table3().including(&TRUTH);
    let r = Renderer::new(scene().view(), &ranges, options).unwrap();
    let mut s = r.scratch();
    let mut out = Array2::zeros((N, N));
    r.render(&TRUTH, Model::Dgmn, Some(seed), &mut s, &mut out)
        .unwrap();
    out
}

#[test]
fn the_sensor_noise_of_a_jpeg_photo_is_calibrated_in_closed_loop() {
    let table = dgmn_degrade::texture::ijg_luma_table(75).to_vec();
    let mut inp = input(jpeg_photo(21, &table));
    inp.jpeg = Some(dgmn_fit::JpegOrigin {
        table: table.clone(),
        grid_offset: [0, 0],
    });
    let settings = FitSettings {
        agents: 8,
        iters: 8,
        ..FitSettings::default()
    };
    let mut prep = dgmn_fit::prepare(&inp, &settings, None).unwrap();
    let before = prep.noise;
    let res = dgmn_fit::run(&mut prep, &mut NoObserver).unwrap();
    let cal = prep
        .camera
        .noise_calibration
        .clone()
        .expect("a measured Poisson–Gaussian noise is calibrated");
    assert_eq!(
        before,
        NoiseModel::PoissonGaussian {
            a: cal.before.0,
            b: cal.before.1
        }
    );
    assert!(cal.bins >= 2, "{cal:?}");
    assert!(cal.error_after <= cal.error_before, "{cal:?}");
    // The calibrated sensor σ at the backlight's level is the true sensor's, within 5 %.
    let (a, b) = cal.after;
    let (got, want) = ((a * 0.6 + b).sqrt(), (A * 0.6 + B).sqrt());
    assert!(
        (got / want - 1.0).abs() < 0.05,
        "σ(0.6) {got} vs {want}: {cal:?}"
    );
    // What the fit renders from here on (params.toml, synthetic.png) is the calibrated noise.
    assert_eq!(prep.noise, NoiseModel::PoissonGaussian { a, b });
    let out = dgmn_fit::build_outputs(&prep, &res).unwrap();
    let report: serde_json::Value =
        serde_json::from_slice(&out.files.iter().find(|f| f.0 == "report.json").unwrap().1)
            .unwrap();
    assert!(report["camera"]["noise_calibration"]["error_after"].is_number());
}
