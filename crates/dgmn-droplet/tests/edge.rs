//! The profile across a drop's outline (`dgmn_droplet::edge_profile`) on sharp scenes whose
//! profile is known: a flat drop, with an inner rim and a rim ring painted at known distances,
//! a nozzle at the border and a satellite, which must be left out.

use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{BacklightSpec, Body, SharpScene, edge_profile};
use ndarray::Array2;

fn scene(inner_rim: Vec<(f32, f32)>, rim: Vec<(f32, f32)>, satellite: (f64, f64)) -> SharpScene {
    let disc = |cx: f64, cy: f64, r: f64| Body::Ellipse {
        ellipse: Ellipse {
            cx,
            cy,
            a: r,
            b: r,
            angle_deg: 0.0,
        },
        spot: false,
    };
    SharpScene {
        height: 200,
        width: 240,
        backlight: BacklightSpec {
            level: 0.6,
            origin: (120.0, 100.0),
            degree: 1,
            coefficients: vec![1.0, 0.08, -0.05],
        },
        transmission: 0.08,
        // The main drop, a satellite, and a "nozzle" cut by the left border.
        bodies: vec![
            disc(130.0, 100.0, 45.0),
            disc(satellite.0, satellite.1, 9.0),
            disc(-5.0, 100.0, 30.0),
        ],
        spot: None,
        rim,
        inner_rim,
        nozzle: None,
    }
}

fn field(s: &SharpScene) -> Array2<f32> {
    let mut b = s.clone();
    b.bodies.clear();
    b.rim.clear();
    b.render().unwrap()
}

#[test]
fn a_flat_drop_s_profile_is_its_transmission_then_the_backlight() {
    let s = scene(Vec::new(), Vec::new(), (215.0, 40.0));
    let p = edge_profile(&s.render().unwrap(), &field(&s), 0.55).expect("a drop");
    assert_eq!((p.from, p.mean.len()), (-8, 20));
    for (k, m) in p.mean.iter().enumerate() {
        let (d, m) = (p.centre(k), m.expect("every bin measured"));
        // Away from the anti-aliased outline pixel, exactly τ_d inside and 1 outside.
        if d < -1.0 {
            assert!((m - 0.08).abs() < 2e-3, "bin {d}: {m}");
        } else if d > 1.0 {
            assert!((m - 1.0).abs() < 2e-3, "bin {d}: {m}");
        }
    }
}

#[test]
fn the_profile_shows_a_known_inner_rim_and_ring_and_leaves_other_objects_out() {
    let inner = vec![(0.5, 0.0), (3.5, 0.05), (6.5, 0.0)];
    let rim = vec![(0.5, 0.0), (3.5, 0.04), (6.5, 0.0)];
    // The satellite 8 px beyond the main drop's outline, inside the profile's reach.
    let s = scene(inner, rim, (130.0 + 45.0 + 8.0 + 9.0, 100.0));
    let p = edge_profile(&s.render().unwrap(), &field(&s), 0.55).expect("a drop");
    let at = |d: f32| p.mean[(d - p.from as f32 - 0.5).round() as usize].unwrap();
    // A 1-px bin about a triangle's peak of half-width 3 px averages 1 − 1/12 of the peak.
    let peak = 1.0 - 1.0 / 12.0;
    assert!(
        (at(-3.5) - (0.08 + 0.05 * peak)).abs() < 4e-3,
        "3.5 px inside: {}",
        at(-3.5)
    );
    assert!(
        (at(-6.5) - 0.08).abs() < 4e-3,
        "6.5 px inside: {}",
        at(-6.5)
    );
    assert!(
        (at(3.5) - (1.0 + 0.04 * peak)).abs() < 4e-3,
        "3.5 px outside: {}",
        at(3.5)
    );
    assert!((at(9.5) - 1.0).abs() < 2e-3, "9.5 px outside: {}", at(9.5));
    // The satellite's dark pixels are left out: every bin beyond the ring is the backlight.
    for (k, m) in p.mean.iter().enumerate() {
        if p.centre(k) > 7.0 {
            let m = m.expect("measured");
            assert!((m - 1.0).abs() < 2e-3, "bin {}: {m}", p.centre(k));
        }
    }
}
