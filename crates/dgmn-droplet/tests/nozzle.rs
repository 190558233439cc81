//! The nozzle (`dgmn_droplet::nozzle`): drawn in a sharp scene with a known boundary, tilt and
//! profile, then measured back from the rendered frame by the frame analysis.

use dgmn_droplet::spot::Ellipse;
use dgmn_droplet::{BacklightSpec, Body, FrameOptions, Nozzle, SharpScene, analyze_frame};

const W: usize = 900;
const H: usize = 700;

/// A soft boundary: 0.15 deep inside, 0.3 at the face, 0.45 at the line, 1 at 60 px out.
fn profile() -> Vec<(f32, f32)> {
    vec![
        (-80.0, 0.15),
        (-30.0, 0.3),
        (0.0, 0.45),
        (20.0, 0.75),
        (40.0, 0.93),
        (60.0, 1.0),
    ]
}

fn scene(nozzle: Option<Nozzle>) -> SharpScene {
    SharpScene {
        height: H,
        width: W,
        backlight: BacklightSpec {
            level: 0.6,
            origin: (450.0, 350.0),
            degree: 1,
            coefficients: vec![1.0, 0.05, -0.03],
        },
        transmission: 0.06,
        bodies: vec![
            Body::Ellipse {
                ellipse: Ellipse {
                    cx: 470.0,
                    cy: 360.0,
                    a: 45.0,
                    b: 40.0,
                    angle_deg: 90.0,
                },
                spot: false,
            },
            // A satellite close to the nozzle, on the rays and the profile's path.
            Body::Ellipse {
                ellipse: Ellipse {
                    cx: 290.0,
                    cy: 370.0,
                    a: 9.0,
                    b: 9.0,
                    angle_deg: 0.0,
                },
                spot: false,
            },
        ],
        spot: None,
        rim: Vec::new(),
        inner_rim: Vec::new(),
        nozzle,
    }
}

/// The boundary through (240, 350), its normal 4° below +x.
fn nozzle() -> Nozzle {
    Nozzle {
        x: 240.0,
        y: 350.0,
        normal_deg: 4.0,
        profile: profile(),
    }
}

#[test]
fn the_nozzle_multiplies_the_backlight_by_its_profile_and_is_not_a_drop() {
    let with = scene(Some(nozzle())).render().unwrap();
    let without = scene(None).render().unwrap();
    let n = nozzle();
    let (s, c) = n.normal_deg.to_radians().sin_cos();
    let mut far = 0;
    for ((r, col), &v) in with.indexed_iter() {
        let (x, y) = (col as f64, r as f64);
        let d = (x - n.x) * c + (y - n.y) * s;
        let o = without[[r, col]];
        if d >= 60.0 {
            assert_eq!(v.to_bits(), o.to_bits(), "at ({x}, {y}), {d:.1} px out");
            far += 1;
        } else {
            let want = o * n.transmission_at(x, y);
            assert!((v - want).abs() < 1e-6, "at ({x}, {y}): {v} against {want}");
        }
    }
    assert!(far > W * H / 2);
    assert!((n.transmission_at(240.0, 350.0) - 0.45).abs() < 1e-6);
    assert!((n.transmission_at(240.0 + 10.0 * c, 350.0 + 10.0 * s) - 0.6).abs() < 1e-5);
    assert!((n.transmission_at(0.0, 350.0) - 0.15).abs() < 1e-6);
    assert_eq!(scene(Some(nozzle())).mask(), scene(None).mask());
    // Its side of the boundary is the "don't care" of segmentation labels.
    let nm = scene(Some(nozzle())).nozzle_mask();
    for ((r, col), &v) in nm.indexed_iter() {
        let d = (col as f64 - n.x) * c + (r as f64 - n.y) * s;
        assert_eq!(v, d <= 0.0, "at ({col}, {r}), {d:.2} px");
    }
    assert!(!scene(None).nozzle_mask().iter().any(|&v| v));
}

#[test]
fn the_frame_analysis_measures_the_nozzle_it_was_drawn_with() {
    let frame = scene(Some(nozzle())).render().unwrap();
    let a = analyze_frame(&frame, &FrameOptions::default()).unwrap();
    let m = a.main_drop().expect("a main drop").clone();
    let got = a.nozzle.clone().expect("a nozzle");
    let truth = nozzle();
    assert!(
        (got.normal_deg - truth.normal_deg).abs() < 0.5,
        "normal {} against {}",
        got.normal_deg,
        truth.normal_deg
    );
    // The measured boundary is where the frame analysis cuts the nozzle (below 0.6 of its
    // backlight estimate); the profile is measured from there: compare in the drawn frame.
    let (s, c) = truth.normal_deg.to_radians().sin_cos();
    let d_drop = (m.cx - truth.x) * c + (m.cy - truth.y) * s;
    let shift = d_drop - got.distance_px;
    // Half the open field's light: 3.3 px out on the drawn profile.
    assert!(
        (shift - 10.0 / 3.0).abs() < 2.0,
        "boundary {shift:.1} px from the drawn line"
    );
    assert!(got.support >= 100, "support {}", got.support);
    let mut worst: (f32, f32) = (0.0, 0.0);
    for &(d, t) in &got.profile {
        let dt = f64::from(d) + shift;
        if dt > 56.0 {
            continue;
        }
        let (x, y) = (truth.x + dt * c, truth.y + dt * s);
        let want = truth.transmission_at(x, y);
        if (t - want).abs() > worst.1 {
            worst = (d, (t - want).abs());
        }
    }
    // The backlight's gradient over the 32-px reference band and the tilt's sampling.
    assert!(
        worst.1 < 0.03,
        "profile off by {} at {} px",
        worst.1,
        worst.0
    );
    assert_eq!(got.profile.last().map(|p| p.1), Some(1.0));
    assert!(
        got.profile[0].0 <= -100.0,
        "profile from {}",
        got.profile[0].0
    );
}

#[test]
fn a_frame_without_an_edge_object_has_no_nozzle() {
    let frame = scene(None).render().unwrap();
    let a = analyze_frame(&frame, &FrameOptions::default()).unwrap();
    assert!(a.main_drop().is_some());
    assert!(a.nozzle.is_none(), "{:?}", a.nozzle);
}
