//! Tests of the sharp scenes ([`super`]).

use super::*;

pub(super) fn scene() -> SharpScene {
    SharpScene {
        height: 120,
        width: 160,
        backlight: BacklightSpec {
            level: 0.6,
            origin: (80.0, 60.0),
            degree: 1,
            coefficients: vec![1.0, 0.1, -0.05],
        },
        transmission: 0.05,
        bodies: vec![
            Body::Ellipse {
                ellipse: Ellipse {
                    cx: 90.0,
                    cy: 60.0,
                    a: 30.0,
                    b: 24.0,
                    angle_deg: 90.0,
                },
                spot: true,
            },
            Body::Chain {
                points: vec![(20.0, 60.0, 3.0), (55.0, 60.0, 2.0), (62.0, 60.0, 4.0)],
            },
        ],
        spot: Some(SpotModel {
            ratio_major: 0.3,
            ratio_minor: 0.25,
            offset_x: 0.0,
            offset_y: 0.05,
            level: 1.5,
            shape: 2.5,
        }),
        rim: vec![(1.0, 0.0), (3.0, 0.03), (5.0, 0.0)],
        inner_rim: Vec::new(),
        nozzle: None,
    }
}

#[test]
fn a_scene_has_its_levels_area_spot_and_rim() {
    let s = scene();
    let img = s.render().unwrap();
    // Backlight far from the bodies.
    let mons = monomials(1);
    assert!((img[[5, 150]] - s.backlight.at(150.0, 5.0, &mons)).abs() < 1e-6);
    // The drop's dark annulus and its spot (saturated: B·1.5 > 1 is clipped).
    // (The spot's tail, 2^(−ρ^β), is negligible beyond ρ ≈ 2.8: 26 px below its centre.)
    let b = s.backlight.at(90.0, 87.0, &mons);
    assert!(
        (img[[87, 90]] - b * 0.05).abs() < 0.002,
        "{}",
        img[[87, 90]]
    );
    assert!(img[[61, 90]] > 0.8, "spot {}", img[[61, 90]]);
    // The rim: brighter than the backlight 3 px outside the outline (a = 30 along y).
    let (yr, br) = (60 + 30 + 3, s.backlight.at(90.0, 93.0, &mons));
    assert!(img[[yr, 90]] > br * 1.02, "rim {} vs {br}", img[[yr, 90]]);
    // The chain is dark.
    assert!(img[[60, 40]] < 0.1 && img[[64, 40]] > 0.5);
    // The drop's area: π a b within a pixel of perimeter.
    let mut alone = s.clone();
    alone.bodies.truncate(1);
    let area = alone.mask().iter().filter(|m| **m).count() as f64;
    let want = std::f64::consts::PI * 30.0 * 24.0;
    assert!((area - want).abs() < 0.01 * want, "{area} vs {want}");
}

/// The tile shortcut changes no pixel: the scene, moved about and rotated so that bodies
/// meet tile corners and the frame's edges, against the per-pixel loop.
#[test]
fn tiles_do_not_change_the_image() {
    for k in 0..12 {
        let mut s = scene();
        let t = f64::from(k);
        if let Body::Ellipse { ellipse, .. } = &mut s.bodies[0] {
            ellipse.cx = 30.0 + 11.3 * t;
            ellipse.cy = 10.0 + 9.7 * t;
            ellipse.angle_deg = 17.0 * t;
        }
        let mut a = Array2::zeros((120, 160));
        let mut b = Array2::zeros((120, 160));
        s.render_impl(&mut a, true, 1.0).unwrap();
        s.render_impl(&mut b, false, 1.0).unwrap();
        assert_eq!(a, b, "case {k}");
    }
}

/// The light before the sensor is the clipped scene wherever that is below 1, and goes
/// above 1 where a bright spot does (a spot of level 2.4 on a backlight of 0.6).
#[test]
fn radiance_is_the_scene_before_its_clip() {
    let mut s = scene();
    if let Some(m) = s.spot.as_mut() {
        m.level = 2.4;
    }
    let (mut clipped, mut light) = (Array2::zeros((120, 160)), Array2::zeros((120, 160)));
    s.render_into(&mut clipped).unwrap();
    s.render_radiance_into(&mut light).unwrap();
    let mut above = 0;
    for (&c, &l) in clipped.iter().zip(light.iter()) {
        assert_eq!(c, l.min(1.0));
        above += usize::from(l > 1.0);
    }
    assert!(above > 20, "{above} pixels above 1");
    assert!(light.iter().all(|&v| v >= 0.0 && v.is_finite()));
}

/// The bodies that describe a mask render back to nearly that mask: procedural drops with
/// tails and satellites, rotated.
#[test]
fn described_masks_render_back() {
    use crate::{DropletSpec, RandomDropletConfig, Shape, render_ideal};
    let cfg = RandomDropletConfig {
        shapes: Shape::ALL.to_vec(),
        ..RandomDropletConfig::default()
    };
    for i in 0..24 {
        let spec = DropletSpec::random(
            7,
            i,
            &RandomDropletConfig {
                angle_deg: (0.0, 180.0),
                ..cfg.clone()
            },
        )
        .unwrap();
        let ideal = render_ideal(&spec).unwrap();
        let mask = ideal.mapv(|v| v < 0.5 * (spec.background + spec.droplet));
        let found = describe_mask(&mask, 20, None);
        let scene = SharpScene {
            height: spec.height,
            width: spec.width,
            backlight: BacklightSpec::flat(0.9),
            transmission: 0.1,
            bodies: found.iter().map(|f| f.body.clone()).collect(),
            spot: None,
            rim: Vec::new(),
            inner_rim: Vec::new(),
            nozzle: None,
        };
        let back = scene.mask();
        let (mut inter, mut uni) = (0usize, 0usize);
        for (&a, &b) in mask.iter().zip(back.iter()) {
            inter += usize::from(a && b);
            uni += usize::from(a || b);
        }
        let iou = inter as f64 / uni as f64;
        assert!(iou > 0.93, "droplet {i} ({:?}): IoU {iou:.3}", spec.shape);
    }
}

#[test]
fn moving_the_backlight_origin_keeps_the_field() {
    let b = scene().backlight;
    let m = b.moved_to((10.0, 30.0));
    let mons = monomials(1);
    for (x, y) in [(0.0, 0.0), (100.0, 50.0), (150.0, 110.0)] {
        assert!((b.at(x, y, &mons) - m.at(x, y, &mons)).abs() < 1e-5);
    }
    let bad = BacklightSpec {
        coefficients: vec![1.0],
        ..scene().backlight
    };
    assert!(bad.validate().is_err());
}
