//! Camera records from fit outputs with known scenes, the model's file, and the statistics of
//! the scenes it draws.

use dgmn_camera::{CameraModel, PhotoRecord};
use dgmn_degrade::{DgmnParams, Model, NoiseModel, NoiseTexture, ParamRanges, ParamsFile};
use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{BacklightSpec, Body, SharpScene, SpotModel};

const SPOT: SpotModel = SpotModel {
    ratio_major: 0.3,
    ratio_minor: 0.25,
    offset_x: 0.0,
    offset_y: 0.05,
    level: 1.5,
    shape: 2.5,
};

/// A fit's outputs for a scene with a main drop of semi-axes `(a, b)` at `(130, 120)`, an
/// optional satellite 90 px to its left, a backlight of `level` with a gradient.
fn fit_outputs(
    a: f64,
    b: f64,
    level: f32,
    satellite: bool,
    kv: f64,
) -> (ndarray::Array2<f32>, String, String) {
    let mut bodies = vec![Body::Ellipse {
        ellipse: Ellipse {
            cx: 130.0,
            cy: 120.0,
            a,
            b,
            angle_deg: 90.0,
        },
        spot: true,
    }];
    if satellite {
        bodies.push(Body::Ellipse {
            ellipse: Ellipse {
                cx: 40.0,
                cy: 122.0,
                a: 13.0,
                b: 12.0,
                angle_deg: 0.0,
            },
            spot: true,
        });
    }
    let scene = SharpScene {
        height: 256,
        width: 256,
        backlight: BacklightSpec {
            level,
            origin: (130.0, 120.0),
            degree: 1,
            coefficients: vec![1.0, 0.06, -0.02],
        },
        transmission: 0.05,
        bodies,
        spot: Some(SPOT),
        rim: vec![(4.0, 0.0), (6.0, 0.02), (8.0, 0.0)],
        inner_rim: Vec::new(),
        nozzle: None,
    };
    let ideal = scene.render().unwrap();
    let pf = ParamsFile {
        params: DgmnParams {
            kv,
            theta: 0.0,
            ..DgmnParams::default()
        },
        model: Some(Model::Dgmn),
        noise: Some(NoiseModel::PoissonGaussian { a: 2e-4, b: 1e-6 }),
        noise_seed: Some(0),
        ranges: Some(ParamRanges::table3().including(&DgmnParams {
            kv,
            theta: 0.0,
            ..DgmnParams::default()
        })),
        texture: Some(NoiseTexture::Jpeg {
            table: dgmn_degrade::texture::ijg_luma_table(75).to_vec(),
            grid_offset: [3, 4],
            pre_kernel: vec![],
        }),
    };
    let report = serde_json::json!({
        "roi": [100, 200, 256, 256],
        "photo_size": [2048, 1536],
        "frame": {"flight_deg": 2.0},
        "scene": {
            "transmission": 0.05,
            "spot": {"model": {"model": SPOT}},
            "rim": {"profile": [[4.0, 0.0], [6.0, 0.02], [8.0, 0.0]]}
        }
    });
    (ideal, pf.to_toml_string(), report.to_string())
}

fn record(a: f64, b: f64, level: f32, satellite: bool, kv: f64, name: &str) -> PhotoRecord {
    let (ideal, params, report) = fit_outputs(a, b, level, satellite, kv);
    PhotoRecord::from_fit(name, name, &ideal, &params, &report).unwrap()
}

#[test]
fn a_record_recovers_the_scene() {
    let r = record(55.0, 45.0, 0.58, true, 1.5, "p1");
    assert!(
        (r.drop_diameter() / (2.0 * (55.0f64 * 45.0).sqrt()) - 1.0).abs() < 0.02,
        "{:?}",
        r.main
    );
    assert!((r.aspect() - 55.0 / 45.0).abs() < 0.03, "{:?}", r.main);
    assert!(
        (r.main.angle_deg.rem_euclid(180.0) - 90.0).abs() < 2.0,
        "{:?}",
        r.main
    );
    assert_eq!(r.satellites(), 1, "{:?}", r.others);
    let Body::Ellipse { ellipse: sat, spot } = &r.others[0] else {
        panic!("an ellipse")
    };
    assert!(
        (sat.cx + 90.0).abs() < 1.0 && (sat.cy - 2.0).abs() < 1.0,
        "{sat:?}"
    );
    assert!(*spot && r.main_spot);
    // The backlight about the main drop: the level there and the gradient per 100 px.
    assert!(
        (r.backlight.level - 0.58).abs() < 0.005,
        "{:?}",
        r.backlight
    );
    assert!(
        (r.backlight.coefficients[1] - 0.06).abs() < 0.005,
        "{:?}",
        r.backlight
    );
    assert!((r.transmission - 0.05).abs() < 1e-6);
    assert_eq!(r.spot, Some(SPOT));
    assert_eq!(r.roi, [100, 200, 256, 256]);
    assert_eq!(r.flight_deg, Some(2.0));
    assert!(matches!(r.texture, NoiseTexture::Jpeg { .. }));
    // Without a noise model, or with an ideal without a drop: errors naming the photograph.
    let (ideal, params, report) = fit_outputs(55.0, 45.0, 0.58, false, 1.5);
    let bare = DgmnParams::default().to_toml_string();
    let e = PhotoRecord::from_fit("p2", "p2", &ideal, &bare, &report)
        .unwrap_err()
        .to_string();
    assert!(e.contains("p2") && e.contains("noise"), "{e}");
    let flat = ndarray::Array2::from_elem((64, 64), 0.5f32);
    assert!(PhotoRecord::from_fit("p3", "p3", &flat, &params, &report).is_err());
}

fn model() -> CameraModel {
    CameraModel::from_records(vec![
        record(55.0, 45.0, 0.58, true, 1.5, "p1"),
        record(48.0, 44.0, 0.55, false, 1.0, "p2"),
        record(62.0, 50.0, 0.61, false, 2.0, "p3"),
        record(50.0, 50.0, 0.57, true, 1.2, "p4"),
    ])
    .unwrap()
}

#[test]
fn the_model_round_trips_and_names_other_formats() {
    let m = model();
    assert_eq!(m.records.len(), 4);
    assert_eq!(m.summary.with_spot, 4);
    // The camera's texture is its coding, whatever the windows' grid offsets.
    assert!(matches!(
        &m.texture,
        NoiseTexture::Jpeg {
            grid_offset: [0, 0],
            ..
        }
    ));
    let text = m.to_toml().unwrap();
    let back = CameraModel::from_toml(&text, "cam").unwrap();
    assert_eq!(back, m);
    let old = text.replace("format = 1", "format = 0");
    let e = CameraModel::from_toml(&old, "cam").unwrap_err().to_string();
    assert!(
        e.contains("format 0") && e.contains("dgmn camera --photos"),
        "{e}"
    );
    let e = CameraModel::from_toml("a = 1", "cam")
        .unwrap_err()
        .to_string();
    assert!(e.contains("not written by `dgmn camera`"), "{e}");
    assert!(CameraModel::from_records(vec![]).is_err());
    // Records coded differently are not one camera's.
    let mut other = record(50.0, 45.0, 0.58, false, 1.0, "white");
    other.texture = NoiseTexture::White;
    let e = CameraModel::from_records(vec![record(55.0, 45.0, 0.58, true, 1.5, "p1"), other])
        .unwrap_err()
        .to_string();
    assert!(e.contains("white"), "{e}");
}

/// The scenes' statistics follow the records: sizes, the share with a satellite, backlight
/// levels, and every scene is a function of its seed.
#[test]
fn drawn_scenes_follow_the_camera() {
    let m = model();
    let n = 400;
    let (mut d, mut lv, mut sats) = (Vec::new(), Vec::new(), 0usize);
    for i in 0..n {
        let (scene, info) = m.scene(i % 4, 1000 + i as u64, 230).unwrap();
        d.push(info.diameter);
        lv.push(f64::from(info.background));
        sats += usize::from(info.satellites > 0);
        assert_eq!(scene.height, 230);
        assert!(scene.bodies.len() == 1 + info.satellites + info.ligaments);
        // The main drop sits within ±1/8 of the side of the centre.
        assert!((info.cx - 114.5).abs() <= 230.0 / 8.0 + 1e-9);
        assert!((info.cy - 114.5).abs() <= 230.0 / 8.0 + 1e-9);
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let rec_d: Vec<f64> = m.records.iter().map(|r| r.drop_diameter()).collect();
    let want = {
        let mut v = rec_d.clone();
        v.sort_by(f64::total_cmp);
        0.5 * (v[1] + v[2])
    };
    let got = med(&mut d);
    assert!(
        (got / want - 1.0).abs() < 0.05,
        "median diameter {got} vs {want}"
    );
    let (lo, hi) = (
        rec_d.iter().copied().fold(f64::INFINITY, f64::min),
        rec_d.iter().copied().fold(0.0, f64::max),
    );
    let inside = d
        .iter()
        .filter(|&&x| x > 0.85 * lo && x < 1.15 * hi)
        .count();
    assert!(
        inside as f64 > 0.97 * n as f64,
        "{inside} of {n} within the records' range"
    );
    let share = sats as f64 / n as f64;
    assert!(
        (share - 0.5).abs() < 0.08,
        "{share} of scenes with a satellite (2 of 4 records)"
    );
    let lvl = med(&mut lv);
    assert!((lvl - 0.575).abs() < 0.02, "median level {lvl}");
    let a = m.scene(2, 77, 230).unwrap();
    assert_eq!(a, m.scene(2, 77, 230).unwrap());
    assert_ne!(a.0, m.scene(2, 78, 230).unwrap().0);
    assert!(m.scene(9, 1, 230).is_err());
    // The drawn scenes render.
    let img = a.0.render().unwrap();
    assert!(img.iter().all(|v| v.is_finite() && (0.0..=1.0).contains(v)));
}

/// The spot is smoothed as the other quantities are: the log of its size, exponent and height
/// spread by their bandwidths about the state's own spot (medians at the record's), the
/// records' own spot without them, independent of each other, and the draws before them
/// (geometry, window, level) are the same with and without and as before the spot bandwidths
/// (so camera models written before them draw what they did).
#[test]
fn drawn_spots_spread_about_the_states_spot() {
    let mut recs: Vec<PhotoRecord> = (0..4)
        .map(|k| record(55.0, 45.0, 0.58, false, 1.5, &format!("s{k}")))
        .collect();
    for (k, r) in recs.iter_mut().enumerate() {
        let f = 1.0 + 0.15 * k as f64;
        r.spot = Some(SpotModel {
            ratio_major: 0.2 * f,
            ratio_minor: 0.18 * f,
            shape: 2.0 * f,
            level: 1.5 + 0.2 * k as f32,
            ..SPOT
        });
    }
    let m = CameraModel::from_records(recs).unwrap();
    let bw = m.bandwidths;
    for h in [bw.log_spot_size, bw.log_spot_shape, bw.log_spot_level] {
        assert!(h > 0.05 && h < 0.4, "{bw:?}");
    }
    let mut still = m.clone();
    still.bandwidths.log_spot_size = 0.0;
    still.bandwidths.log_spot_shape = 0.0;
    still.bandwidths.log_spot_level = 0.0;
    let state = 1;
    let own = m.records[state].spot.unwrap();
    let td = f64::from(m.records[state].transmission);
    let (mut size, mut shape, mut height) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..600u64 {
        let (a, ia) = m.scene(state, 5000 + i, 230).unwrap();
        let (b, ib) = still.scene(state, 5000 + i, 230).unwrap();
        assert_eq!(ia, ib, "the draws before the spot's");
        assert_eq!(a.bodies, b.bodies);
        assert_eq!(b.spot, Some(own));
        let s = a.spot.unwrap();
        assert_eq!((s.offset_x, s.offset_y), (own.offset_x, own.offset_y));
        size.push((s.ratio_major / own.ratio_major).ln());
        shape.push((s.shape / own.shape).ln());
        height.push(((f64::from(s.level) - td) / (f64::from(own.level) - td)).ln());
    }
    // The three are drawn independently.
    let corr = |x: &[f64], y: &[f64]| {
        let n = x.len() as f64;
        let (mx, my) = (x.iter().sum::<f64>() / n, y.iter().sum::<f64>() / n);
        let c: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
        let vx: f64 = x.iter().map(|a| (a - mx).powi(2)).sum();
        let vy: f64 = y.iter().map(|b| (b - my).powi(2)).sum();
        c / (vx * vy).sqrt()
    };
    for (x, y) in [(&size, &shape), (&size, &height), (&shape, &height)] {
        let r = corr(x, y);
        assert!(r.abs() < 0.15, "correlated spot draws: r = {r}");
    }
    // The draws before the spot's are those of the version before the spot bandwidths
    // (commit 8a8e4ea, printed from `model()`'s scenes of state 1).
    let golden = [
        (11, 96.9971101144239, 136.6299945917603, 95.86687628005505),
        (
            12,
            134.23985853399478,
            124.68848664719668,
            99.24431483065393,
        ),
        (13, 86.02086748432724, 91.53926894326267, 98.91461185625683),
    ];
    let old = model();
    for (seed, cx, cy, d) in golden {
        let (_, i) = old.scene(1, seed, 230).unwrap();
        assert!(
            (i.cx - cx).abs() < 1e-6 && (i.cy - cy).abs() < 1e-6 && (i.diameter - d).abs() < 1e-6,
            "seed {seed}: {i:?}"
        );
    }
    for (name, v, h) in [
        ("size", &mut size, bw.log_spot_size),
        ("shape", &mut shape, bw.log_spot_shape),
        ("height", &mut height, bw.log_spot_level),
    ] {
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / v.len() as f64).sqrt();
        assert!(
            mean.abs() < 0.15 * h,
            "{name}: mean log scale {mean} (bandwidth {h})"
        );
        assert!(
            (sd / h - 1.0).abs() < 0.1,
            "{name}: sd {sd} against bandwidth {h}"
        );
    }
}

/// A render of `rec`'s own scene as the camera samples are rendered (its light degraded by its
/// blur, noise and texture, then clipped), with noise seed `seed`, and its main drop.
fn own_render(rec: &PhotoRecord, seed: u64) -> (ndarray::Array2<f32>, Ellipse) {
    let mut m = CameraModel::from_records(vec![rec.clone()]).unwrap();
    m.bandwidths = dgmn_camera::Bandwidths::NONE;
    let (scene, info) = m.scene(0, seed, 256).unwrap();
    let mut light = ndarray::Array2::zeros((256, 256));
    scene.render_radiance_into(&mut light).unwrap();
    let options = dgmn_degrade::RenderOptions {
        noise: Some(rec.noise),
        texture: rec.texture.clone(),
        ..Default::default()
    };
    let img = dgmn_degrade::degrade(light.view(), &rec.params, rec.model, &options, Some(seed))
        .unwrap()
        .mapv(|v| v.clamp(0.0, 1.0));
    let drop = Ellipse {
        cx: info.cx,
        cy: info.cy,
        ..rec.main
    };
    (img, drop)
}

#[test]
fn the_spot_loop_finds_the_spot_a_photo_shows() {
    // The truth: a saturating spot (level 3 over a backlight of 0.58: its light peaks at
    // 1.74); the "photograph" is a render of it with a noise seed the loop never uses.
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    let td = f64::from(truth.transmission);
    truth.spot = Some(SpotModel { level: 3.0, ..SPOT });
    let (photo, drop) = own_render(&truth, 77);
    let dark = truth.transmission * truth.backlight.level;
    let counts = dgmn_droplet::spot::bright_counts(&photo, &drop, dark).unwrap();
    assert!(
        counts.clip_px > 50 && counts.half_px > counts.clip_px,
        "{counts:?}"
    );
    // The fitted spot: too dim and too wide, as the fits' are.
    let mut rec = truth.clone();
    rec.spot = Some(SpotModel {
        level: (td + (3.0 - td) / 1.35) as f32,
        ratio_major: SPOT.ratio_major * 1.07,
        ratio_minor: SPOT.ratio_minor * 1.07,
        ..SPOT
    });
    let cal = dgmn_camera::calibrate_spot(&mut rec, &counts)
        .unwrap()
        .expect("a spot to calibrate");
    assert!(
        cal.error_after < cal.error_before / 3.0,
        "the loop did not close: {cal:?}"
    );
    for (k, photo_n) in [counts.half_px, counts.clip_px].into_iter().enumerate() {
        let r = cal.after[k] / photo_n as f64;
        assert!((0.85..1.15).contains(&r), "count {k}: {r} ({cal:?})");
    }
    let kept = rec.spot.unwrap();
    assert!(kept.level > 2.6 && kept.level < 3.5, "{kept:?} ({cal:?})");
    assert_eq!(
        rec.spot_calibration, None,
        "calibrate_spot returns the record, from_fit keeps it"
    );
    // Without a spot in the photograph the record is left as fitted.
    let mut none = truth.clone();
    let tiny = dgmn_droplet::spot::BrightCounts {
        half_px: 3,
        ..counts
    };
    assert_eq!(dgmn_camera::calibrate_spot(&mut none, &tiny).unwrap(), None);
    assert_eq!(none, truth);
}

#[test]
fn the_spot_loop_finds_the_flank_a_photo_shows() {
    // The truth: a flat-topped spot (β = 6) whose light falls off steeply into the dark ring;
    // the fitted spot is a Gaussian-like one (β = 2.5) of the same level and size, whose light
    // reaches further out. The foot count tells them apart, and the loop sharpens the flank.
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    with_inkjet_blur(&mut truth);
    truth.spot = Some(SpotModel {
        level: 2.2,
        shape: 6.0,
        ..SPOT
    });
    let (photo, drop) = own_render(&truth, 77);
    let dark = truth.transmission * truth.backlight.level;
    let counts = dgmn_droplet::spot::bright_counts(&photo, &drop, dark).unwrap();
    let foot = counts.foot_px.expect("the foot counted");
    assert!(foot > counts.half_px, "{counts:?}");
    // The fitted spot: Gaussian-like, of the truth's level and size.
    let gaussian = SpotModel {
        level: 2.2,
        shape: 2.5,
        ..SPOT
    };
    let mut rec = truth.clone();
    rec.spot = Some(gaussian);
    let cal = dgmn_camera::calibrate_spot(&mut rec, &counts)
        .unwrap()
        .expect("a spot to calibrate");
    let (before, after) = (cal.foot_before.unwrap(), cal.foot_after.unwrap());
    assert!(
        before / foot as f64 > 1.15,
        "the Gaussian's foot is not wider: {cal:?}"
    );
    assert!(
        (after / foot as f64 - 1.0).abs() < 0.1,
        "foot {after} against {foot}: {cal:?}"
    );
    for (k, photo_n) in [counts.half_px, counts.clip_px].into_iter().enumerate() {
        let r = cal.after[k] / photo_n as f64;
        assert!((0.85..1.15).contains(&r), "count {k}: {r} ({cal:?})");
    }
    assert!(cal.shape_scale > 1.2, "{cal:?}");
    // Without the foot in the report (an older fit) the exponent stays as fitted.
    let old = dgmn_droplet::spot::BrightCounts {
        foot_level: None,
        foot_px: None,
        ..counts
    };
    let mut rec2 = truth.clone();
    rec2.spot = Some(gaussian);
    let cal2 = dgmn_camera::calibrate_spot(&mut rec2, &old)
        .unwrap()
        .unwrap();
    assert_eq!((cal2.shape_scale, cal2.foot_after), (1.0, None));
    assert_eq!(rec2.spot.unwrap().shape, 2.5);
}

/// Give `rec` the blur of an InkJetDroplet frame's fit (the paper's Table-3 centre is far
/// wider).
fn with_inkjet_blur(rec: &mut PhotoRecord) {
    rec.params = DgmnParams {
        na: 0.137,
        kd: 17,
        ks: 2.35,
        gk: 33,
        gs: 1.95,
        kv: 1.7,
        theta: 114.5,
    };
    rec.ranges = ParamRanges::table3().including(&rec.params);
}

#[test]
fn the_core_loop_finds_the_drop_level_a_photo_shows() {
    // The truth: a drop of transmission 0.08 with a spot; the "photograph" is a render of it
    // with a noise seed the loop never uses, and its interior is measured as a fit does.
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    truth.transmission = 0.08;
    truth.spot = Some(SpotModel { shape: 6.0, ..SPOT });
    with_inkjet_blur(&mut truth);
    let (photo, drop) = own_render(&truth, 77);
    let core = dgmn_droplet::core_level(&photo, &drop).expect("an interior");
    // An independent reading: the interior is the drop's level under the backlight at its
    // centre (the spot ends well inside ρ = 0.6), within the noise and the 8-bit steps.
    let expect = 0.08 * truth.backlight.level;
    assert!(
        (core.level / expect - 1.0).abs() < 0.05,
        "{core:?} against {expect}"
    );
    // The fitted level: 15 % dark, as the 5 % quantile of a noisy core is.
    for start in [0.068f32, 0.095] {
        let mut rec = truth.clone();
        rec.transmission = start;
        let cal = dgmn_camera::calibrate_transmission(&mut rec, &core)
            .unwrap()
            .expect("an interior to calibrate");
        assert!(
            (rec.transmission / 0.08 - 1.0).abs() < 0.03,
            "from {start}: kept {} ({cal:?})",
            rec.transmission
        );
        assert!(
            (cal.after / core.level - 1.0).abs() < 0.02,
            "the renders' interior {} against the photograph's {} ({cal:?})",
            cal.after,
            core.level
        );
        assert_eq!(cal.kept, rec.transmission);
    }
    // A photograph without an interior leaves the record as fitted.
    let mut small = truth.clone();
    let none = dgmn_droplet::CoreLevel { px: 3, ..core };
    assert_eq!(
        dgmn_camera::calibrate_transmission(&mut small, &none).unwrap(),
        None
    );
    assert_eq!(small, truth);
}

#[test]
fn the_rim_loop_finds_the_profile_a_photo_shows_across_the_outline() {
    // The truth: light let through 2–5 px inside the outline, darker just inside it, and a
    // halo 1–5 px outside, all within the blur; the "photograph" is a render of it with a
    // noise seed the loop never uses, measured as a fit measures it.
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    truth.spot = Some(SpotModel { shape: 6.0, ..SPOT });
    with_inkjet_blur(&mut truth);
    truth.inner_rim = vec![
        (0.5, -0.03),
        (1.5, 0.0),
        (3.0, 0.05),
        (5.0, 0.03),
        (7.5, 0.0),
    ];
    truth.rim = vec![(0.5, 0.0), (2.5, 0.05), (4.5, 0.03), (6.5, 0.0)];
    let (photo, _) = own_render(&truth, 77);
    let field = {
        let mut m = CameraModel::from_records(vec![truth.clone()]).unwrap();
        m.bandwidths = dgmn_camera::Bandwidths::NONE;
        let (mut s, _) = m.scene(0, 77, 256).unwrap();
        s.bodies.clear();
        s.rim.clear();
        s.render().unwrap()
    };
    let edge = dgmn_droplet::edge_profile(&photo, &field, 0.55).expect("a drop");
    // The fitted record knows neither.
    let mut rec = truth.clone();
    rec.inner_rim = Vec::new();
    rec.rim = Vec::new();
    let cal = dgmn_camera::calibrate_rim(&mut rec, &edge)
        .unwrap()
        .expect("a profile to calibrate");
    assert!(cal.step > 0, "{cal:?}");
    assert!(
        cal.rms_after < cal.rms_before / 3.0,
        "the loop did not close: rms {} -> {}",
        cal.rms_before,
        cal.rms_after
    );
    // The kept sharp profile has the truth's shape: light 2–5 px inside, a halo outside.
    let at = dgmn_droplet::rim_at;
    let inner: f32 = [2.5, 3.5, 4.5]
        .iter()
        .map(|&d| at(&rec.inner_rim, d))
        .sum::<f32>()
        / 3.0;
    let halo: f32 = [1.5, 2.5, 3.5]
        .iter()
        .map(|&d| at(&rec.rim, d))
        .sum::<f32>()
        / 3.0;
    assert!(
        (0.025..0.07).contains(&inner),
        "inner rim 2.5–4.5 px: {inner} ({:?})",
        rec.inner_rim
    );
    assert!(
        (0.02..0.07).contains(&halo),
        "halo 1.5–3.5 px: {halo} ({:?})",
        rec.rim
    );
    assert!(rec.validate().is_ok());
}

#[test]
fn the_core_loop_leaves_a_drop_within_the_blur_as_fitted() {
    // The paper's Table-3 centre blurs the outline over ~20 px: the annulus ρ 0.6–0.85 (7 px
    // inside) lies within it, its level is the PSF's, and the fitted τ_d stands.
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    truth.transmission = 0.08;
    truth.spot = Some(SpotModel { shape: 6.0, ..SPOT });
    truth.params = DgmnParams::default();
    truth.ranges = ParamRanges::table3().including(&truth.params);
    let (photo, drop) = own_render(&truth, 77);
    let core = dgmn_droplet::core_level(&photo, &drop).expect("an interior");
    let mut rec = truth.clone();
    rec.transmission = 0.068;
    assert_eq!(
        dgmn_camera::calibrate_transmission(&mut rec, &core).unwrap(),
        None
    );
    assert_eq!(rec.transmission, 0.068);
}

#[test]
fn the_noise_loop_finds_the_texture_a_photo_shows() {
    use dgmn_camera::{NoiseTarget, calibrate_texture};
    use dgmn_degrade::texture::{ijg_luma_table, separable_pre_kernel};
    // The truth: sensor noise correlated along columns more than along rows before the JPEG
    // coding, and 10 % stronger than the fit's; the "photograph" is a render of it with a
    // noise seed the loop never uses, measured on its background as a fit measures it.
    let jpeg = |pre_kernel: Vec<f32>| NoiseTexture::Jpeg {
        table: ijg_luma_table(75).to_vec(),
        grid_offset: [0, 0],
        pre_kernel,
    };
    let mut truth = record(40.0, 35.0, 0.58, false, 1.5, "p");
    with_inkjet_blur(&mut truth);
    truth.texture = jpeg(separable_pre_kernel(0.1, 0.3));
    truth.noise = NoiseModel::PoissonGaussian {
        a: 2e-4 * 1.21,
        b: 1e-6 * 1.21,
    };
    let (photo, _) = own_render(&truth, 91);
    let measured = dgmn_measure::background_noise(&photo).unwrap().unwrap();
    let target = NoiseTarget::of(&measured);
    // The fit's: white sensor noise at the fit's σ.
    let mut rec = truth.clone();
    rec.texture = jpeg(vec![]);
    rec.noise = NoiseModel::PoissonGaussian { a: 2e-4, b: 1e-6 };
    let cal = calibrate_texture(&mut rec, &target)
        .unwrap()
        .expect("a JPEG texture to calibrate");
    assert!(
        cal.error_after < cal.error_before / 10.0,
        "the loop did not close: {cal:?}"
    );
    assert!(
        (cal.after.horizontal - target.horizontal).abs() < 0.01
            && (cal.after.vertical - target.vertical).abs() < 0.01
            && (cal.after.sigma / target.sigma - 1.0).abs() < 0.02,
        "{cal:?}"
    );
    let [tx, ty] = cal.pre_taps;
    assert!(
        (tx - 0.1).abs() < 0.1 && (ty - 0.3).abs() < 0.1 && ty > tx,
        "kernel taps {tx}, {ty} against 0.1, 0.3 ({cal:?})"
    );
    assert!((cal.sigma_scale - 1.1).abs() < 0.06, "{cal:?}");
    assert_eq!(rec.texture, jpeg(separable_pre_kernel(tx, ty)));
    // White noise has no texture to match: the record is left as it is.
    let mut white = truth.clone();
    white.texture = NoiseTexture::White;
    let before = white.clone();
    assert_eq!(calibrate_texture(&mut white, &target).unwrap(), None);
    assert_eq!(white, before);
}

#[test]
fn the_dark_loop_finds_the_interior_noise_a_photo_shows() {
    use dgmn_camera::{NoiseTarget, calibrate_dark_noise};
    use dgmn_degrade::texture::ijg_luma_table;
    // The truth: a sensor noise with a read-noise floor (b) under JPEG coding; the
    // "photograph" is a render of it with a noise seed the loop never uses, measured as a fit
    // measures it (its noise level function, and its background).
    let mut truth = record(55.0, 45.0, 0.58, false, 1.5, "p");
    with_inkjet_blur(&mut truth);
    // A flat interior: the coding's artefacts at a spot's flank would hide a weak noise.
    truth.spot = None;
    truth.texture = NoiseTexture::Jpeg {
        table: ijg_luma_table(75).to_vec(),
        grid_offset: [0, 0],
        pre_kernel: vec![],
    };
    let level = f64::from(truth.backlight.level);
    // A read-noise floor, fitted without it and with four times it. The fit's noise has the
    // truth's variance at the backlight.
    for (a, b, b_fit, lower) in [(2e-4, 2e-5, 0.0, false), (2e-4, 2e-5, 8e-5, true)] {
        truth.noise = NoiseModel::PoissonGaussian { a, b };
        let (photo, _) = own_render(&truth, 91);
        let nlf = dgmn_measure::estimate_noise(&photo, None, &Default::default()).unwrap();
        let bg = NoiseTarget::of(&dgmn_measure::background_noise(&photo).unwrap().unwrap());
        let mut rec = truth.clone();
        rec.noise = NoiseModel::PoissonGaussian {
            a: a + (b - b_fit) / level,
            b: b_fit,
        };
        let cal = calibrate_dark_noise(&mut rec, &nlf, &bg)
            .unwrap()
            .expect("an interior to calibrate");
        assert!(cal.intensity < 0.25 * level, "{cal:?}");
        let (before, after) = (
            (cal.sigma_before / cal.photo_sigma).ln().abs(),
            (cal.sigma_after / cal.photo_sigma).ln().abs(),
        );
        assert!(
            before > 0.04
                && after < 0.06
                && after < 0.5 * before
                && cal.error_after < cal.error_before,
            "the loop did not close: {cal:?}"
        );
        assert_eq!(cal.factor < 1.0, lower, "{cal:?}");
        let NoiseModel::PoissonGaussian { a: a2, b: b2 } = rec.noise else {
            panic!("{:?}", rec.noise)
        };
        assert_eq!((a2, b2), cal.after);
        // The variance at the backlight is held.
        assert!(
            ((a2 * level + b2) / (a * level + b) - 1.0).abs() < 1e-9,
            "{cal:?}"
        );
        assert!(
            (b2 - b).abs() < (b_fit - b).abs() / 2.0,
            "b {b2} against {b} ({cal:?})"
        );
    }
    // Noise of another form is left as it is.
    let (photo, _) = own_render(&truth, 91);
    let nlf = dgmn_measure::estimate_noise(&photo, None, &Default::default()).unwrap();
    let bg = NoiseTarget::of(&dgmn_measure::background_noise(&photo).unwrap().unwrap());
    let mut fixed = truth.clone();
    fixed.noise = NoiseModel::Fixed { sigma: 0.01 };
    assert_eq!(calibrate_dark_noise(&mut fixed, &nlf, &bg).unwrap(), None);
}

/// The nozzle of a whole frame's record is drawn where the record saw it (its distance behind
/// the main drop along its normal, which the flight's turn leaves alone), only where its
/// profile reaches into the window, and never in the mask.
#[test]
fn drawn_scenes_show_the_nozzle_where_the_window_reaches_it() {
    let profile = vec![(-60.0, 0.2), (0.0, 0.5), (30.0, 0.9), (60.0, 1.0)];
    let with = |distance: f64| {
        let mut r = record(55.0, 45.0, 0.58, false, 1.5, "p1");
        r.nozzle = Some(dgmn_droplet::NozzleEdge {
            normal_deg: 0.0,
            distance_px: distance,
            profile: profile.clone(),
            support: 100,
        });
        CameraModel::from_records(vec![r]).unwrap()
    };
    let near = with(120.0);
    let far = with(400.0);
    let plain =
        CameraModel::from_records(vec![record(55.0, 45.0, 0.58, false, 1.5, "p1")]).unwrap();
    // The summary counts the nozzle and its distance.
    assert_eq!(near.summary.with_nozzle, 1);
    assert_eq!(near.summary.nozzle_distance.map(|d| d.median), Some(120.0));
    assert_eq!(plain.summary.with_nozzle, 0);
    assert!(plain.summary.nozzle_distance.is_none());
    for seed in 0..40u64 {
        let (scene, info) = near.scene(0, seed, 256).unwrap();
        let (plain_scene, plain_info) = plain.scene(0, seed, 256).unwrap();
        // The same draws with and without a nozzle.
        assert_eq!(scene.bodies, plain_scene.bodies);
        assert_eq!(scene.mask(), plain_scene.mask());
        assert_eq!(info.cx, plain_info.cx);
        let n = scene
            .nozzle
            .as_ref()
            .expect("120 px behind a drop within 32 px of the centre");
        assert!(info.nozzle);
        // The boundary 120 px behind the main drop, along the turned normal.
        let (s, c) = n.normal_deg.to_radians().sin_cos();
        let d = (info.cx - n.x) * c + (info.cy - n.y) * s;
        assert!((d - 120.0).abs() < 1e-9, "{d}");
        // Fixed to the camera: not turned with the flight.
        assert_eq!(n.normal_deg, 0.0);
        let img = scene.render().unwrap();
        let bare = plain_scene.render().unwrap();
        let col = (n.x - 30.0).round();
        if col >= 0.0 {
            let (r, cl) = (n.y.round() as usize, col as usize);
            let ratio = img[[r, cl]] / bare[[r, cl]];
            assert!((ratio - 0.35).abs() < 0.06, "{ratio} at 30 px inside");
        }
        let (far_scene, far_info) = far.scene(0, seed, 256).unwrap();
        assert!(far_scene.nozzle.is_none() && !far_info.nozzle);
        assert_eq!(far_scene, plain_scene);
    }
}

/// A whole frame's report gives the record its nozzle, re-expressed about the ideal's main
/// drop, and only when the main drop is the fitted one.
#[test]
fn a_record_keeps_the_frames_nozzle_when_its_main_drop_was_fitted() {
    let (ideal, params, report) = fit_outputs(55.0, 45.0, 0.58, false, 1.5);
    let mut report: serde_json::Value = serde_json::from_str(&report).unwrap();
    // The ideal's main drop is at (130, 120) in the window at (100, 200): (230, 320) in the
    // frame; the frame's object 2 px to the right of it.
    report["frame"] = serde_json::json!({
        "flight_deg": 0.0,
        "fitted": 1,
        "objects": [
            {"number": 1, "kind": "main_drop", "cx": 232.0, "cy": 320.0},
            {"number": 2, "kind": "satellite", "cx": 150.0, "cy": 320.0}
        ],
        "nozzle": {
            "normal_deg": 0.0,
            "distance_px": 150.0,
            "profile": [[-60.0, 0.2], [0.0, 0.5], [60.0, 1.0]],
            "support": 50
        }
    });
    let r = PhotoRecord::from_fit("f", "f", &ideal, &params, &report.to_string()).unwrap();
    let n = r.nozzle.expect("the frame's nozzle");
    assert!((n.distance_px - 148.0).abs() < 0.5, "{}", n.distance_px);
    report["frame"]["fitted"] = serde_json::json!(2);
    let r = PhotoRecord::from_fit("f", "f", &ideal, &params, &report.to_string()).unwrap();
    assert!(r.nozzle.is_none(), "a satellite was fitted: {:?}", r.nozzle);
    report["frame"]["fitted"] = serde_json::json!(1);
    report["frame"]["nozzle"] = serde_json::Value::Null;
    let r = PhotoRecord::from_fit("f", "f", &ideal, &params, &report.to_string()).unwrap();
    assert!(r.nozzle.is_none());
}
