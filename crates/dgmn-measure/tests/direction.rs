//! The blur ellipse on renders whose blur is known: the flight direction of a motion blur at
//! any angle, its length, and no significant direction without motion.

use dgmn_degrade::{DgmnParams, Model, RenderOptions};
use dgmn_droplet::{IdealFromReal, SegmentOptions, ideal_from_real};
use dgmn_measure::{EdgeOptions, edge_frame, edge_stats};
use ndarray::Array2;

fn disc() -> Array2<f32> {
    Array2::from_shape_fn((230, 230), |(r, c)| {
        let d = ((r as f64 - 114.5).powi(2) + (c as f64 - 114.5).powi(2)).sqrt();
        if d < 50.0 { 0.06 } else { 0.85 }
    })
}

fn render(kv: f64, theta: f64, gs: f64) -> Array2<f32> {
    let p = DgmnParams {
        na: 0.3,
        kd: 1,
        ks: 5.0,
        gk: 15,
        gs,
        kv,
        theta,
    };
    dgmn_degrade::degrade(
        disc().view(),
        &p,
        Model::Dgmn,
        &RenderOptions::default(),
        None,
    )
    .unwrap()
}

fn scene_of(img: &Array2<f32>) -> IdealFromReal {
    ideal_from_real(img, &SegmentOptions::default()).unwrap()
}

fn angle_diff(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(180.0);
    d.min(180.0 - d)
}

#[test]
fn motion_direction_and_length_are_recovered_at_any_angle() {
    for theta in [0.0, 30.0, 90.0, 135.0, 170.0] {
        let img = render(24.0, theta, 1.0);
        let scene = scene_of(&img);
        let frame = edge_frame(&scene, &EdgeOptions::default()).unwrap();
        let e = edge_stats(&img, &frame).unwrap();
        let b = e.blur.expect("an ellipse");
        eprintln!("θ {theta}: {b:?}");
        assert!(b.significant, "θ {theta}: {b:?}");
        assert!(
            angle_diff(b.direction_deg, theta) < 10.0,
            "θ {theta}: direction {}",
            b.direction_deg
        );
        assert!(
            (b.motion_length_px / 24.0 - 1.0).abs() < 0.35,
            "θ {theta}: length {}",
            b.motion_length_px
        );
    }
}

#[test]
fn isotropic_blur_has_no_significant_direction() {
    let img = render(0.0, 0.0, 2.5);
    let scene = scene_of(&img);
    let e = edge_stats(&img, &edge_frame(&scene, &EdgeOptions::default()).unwrap()).unwrap();
    let b = e.blur.unwrap();
    assert!(!b.significant, "{b:?}");
    // The 10–90 width of a Gaussian edge of σ = 2.5 px (the mixture's variance factor
    // widens it a little; the pixel adds 1/12 px²): between 2.56·2.5 and 2.56·3.2.
    assert!((6.4..8.3).contains(&e.width_px), "width {}", e.width_px);
}
