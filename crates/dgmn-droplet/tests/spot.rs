//! The spot model on synthetic photographs with a known spot: a drop rendered with a known
//! ball-lens spot and backlight, blurred, noisy; `ideal_from_real` (`SpotMode::Model`) must
//! recover the model, and the ideal it paints must hold none of the photograph's pixels.

use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{
    BacklightSpec, Body, SegmentOptions, SharpScene, SpotMode, SpotModel, gaussian_smooth,
    ideal_from_real,
};
use ndarray::Array2;

fn truth() -> SpotModel {
    SpotModel {
        ratio_major: 0.30,
        ratio_minor: 0.24,
        offset_x: 0.03,
        offset_y: 0.07,
        level: 1.45,
        shape: 2.5,
    }
}

fn photo(blur: f64, noise: f32, seed: u64) -> Array2<f32> {
    photo_of(truth(), blur, noise, seed)
}

fn photo_of(spot: SpotModel, blur: f64, noise: f32, seed: u64) -> Array2<f32> {
    let scene = SharpScene {
        height: 240,
        width: 240,
        backlight: BacklightSpec {
            level: 0.6,
            origin: (120.0, 120.0),
            degree: 1,
            coefficients: vec![1.0, 0.05, -0.03],
        },
        transmission: 0.05,
        bodies: vec![Body::Ellipse {
            ellipse: Ellipse {
                cx: 121.3,
                cy: 118.6,
                a: 58.0,
                b: 48.0,
                angle_deg: 80.0,
            },
            spot: true,
        }],
        spot: Some(spot),
        rim: Vec::new(),
        inner_rim: Vec::new(),
        nozzle: None,
    };
    // The light before the sensor: the camera blurs it, then clips.
    let mut sharp = Array2::zeros((240, 240));
    scene.render_radiance_into(&mut sharp).unwrap();
    let blurred = gaussian_smooth(&sharp, blur);
    let mut s = seed;
    blurred.mapv(|v| {
        s = s
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let u = (s >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
        (v + noise * u * 3.46).clamp(0.0, 1.0)
    })
}

#[test]
fn the_spot_model_is_recovered() {
    for (blur, noise) in [(1.0, 0.003), (2.0, 0.008)] {
        let img = photo(blur, noise, 5);
        let r = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
        let s = r.spot.as_ref().expect("a spot");
        assert_eq!(s.mode, SpotMode::Model);
        let m = s.model.as_ref().expect("a model").model;
        let t = truth();
        let rel = |a: f64, b: f64| (a / b - 1.0).abs();
        assert!(
            rel(m.ratio_major, t.ratio_major) < 0.12,
            "blur {blur}: {m:?}"
        );
        assert!(
            rel(m.ratio_minor, t.ratio_minor) < 0.12,
            "blur {blur}: {m:?}"
        );
        assert!((m.offset_x - t.offset_x).abs() < 0.03, "blur {blur}: {m:?}");
        assert!((m.offset_y - t.offset_y).abs() < 0.03, "blur {blur}: {m:?}");
        assert!((m.level / t.level - 1.0).abs() < 0.1, "blur {blur}: {m:?}");
        assert!((m.shape - t.shape).abs() <= 1.0, "blur {blur}: {m:?}");
        assert_eq!(s.bodies, 1);
        // The photograph's bright pixels in the drop, counted independently here.
        let meas = s.model.as_ref().unwrap();
        let b = meas.bright.expect("bright counts");
        let e = meas.drop;
        let inside = |r: usize, c: usize| {
            let (u, v) = e.local(c as f64, r as f64);
            (u / e.a).powi(2) + (v / e.b).powi(2) <= 1.0
        };
        let (mut n_half, mut n_clip, mut n_in) = (0, 0, 0);
        for ((r, c), &v) in img.indexed_iter() {
            if inside(r, c) {
                n_in += 1;
                n_half += usize::from(v >= b.half_level);
                n_clip += usize::from(v >= 0.97);
            }
        }
        assert_eq!(
            (b.half_px, b.clip_px, b.drop_px),
            (n_half, n_clip, n_in),
            "{b:?}"
        );
        assert!(
            b.half_px > 100 && b.half_px > b.clip_px,
            "blur {blur}: {b:?}"
        );
        assert!(b.half_level > 0.1 && b.half_level < 0.97, "{b:?}");
    }
}

/// Inside the drop body the ideal is exactly the model (`B · (τ_d + (level − τ_d) · w(ρ))`
/// with the measured model and backlight), not the photograph: the copied spot is not.
#[test]
fn the_ideal_holds_no_photograph_pixels() {
    let img = photo(1.5, 0.01, 1);
    let check = |mode: SpotMode| -> f32 {
        let r = ideal_from_real(
            &img,
            &SegmentOptions {
                spot: mode,
                ..SegmentOptions::default()
            },
        )
        .unwrap();
        let meas = ideal_from_real(&img, &SegmentOptions::default())
            .unwrap()
            .spot
            .unwrap()
            .model
            .unwrap();
        let se = meas.model.ellipse_in(&meas.drop);
        let mut worst = 0f32;
        // Inside the body, 6 px away from its outline.
        for row in 80..160 {
            for col in 80..160 {
                if meas.drop.rho(col as f64, row as f64) > 0.85 {
                    continue;
                }
                let b = r.backlight.field[[row, col]];
                let want =
                    (b * meas
                        .model
                        .transmission(&se, r.transmission, col as f64, row as f64))
                    .clamp(0.0, 1.0);
                worst = worst.max((r.ideal[[row, col]] - want).abs());
            }
        }
        worst
    };
    let (model, copy) = (check(SpotMode::Model), check(SpotMode::Copy));
    assert!(model < 1e-5, "model-painted ideal off the model by {model}");
    assert!(copy > 0.01, "the copied spot is the photograph's: {copy}");
}

/// A small saturated spot (sharp level 2.5 of a backlight of 0.6: 1.5, blurred by σ 3.5 px,
/// then clipped at 1): the fit blurs its model as the camera did, so it finds the sharp level
/// and size (2.17 and 0.202 against 2.5 and 0.2; fitting the blurred profile as the sharp one
/// gave 2.00 and 0.190, and fails the level bound).
#[test]
fn a_saturated_spot_is_fitted_through_the_blur() {
    let t = SpotModel {
        level: 2.5,
        shape: 2.0,
        ratio_major: 0.2,
        ratio_minor: 0.16,
        ..truth()
    };
    let img = photo_of(t, 3.5, 0.006, 9);
    assert!(
        img.iter().filter(|&&v| v >= 1.0).count() > 40,
        "the core is not clipped"
    );
    let r = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    let m = r.spot.unwrap().model.unwrap();
    assert!(m.saturated, "{m:?}");
    let m = m.model;
    assert!((m.level / t.level - 1.0).abs() < 0.15, "{m:?}");
    assert!((m.ratio_major / t.ratio_major - 1.0).abs() < 0.15, "{m:?}");
}
