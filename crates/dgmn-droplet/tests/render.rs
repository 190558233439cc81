//! Generated silhouettes: geometry, anti-aliasing, validation, random draws.

use dgmn_droplet::{
    BrightSpot, DropletError, DropletSpec, RandomDropletConfig, Satellite, SegmentOptions, Shape,
    ideal_from_real, render_ideal, render_ideal_into,
};
use ndarray::Array2;

/// Dark coverage per pixel, from the rendered levels.
fn coverage(img: &Array2<f32>, spec: &DropletSpec) -> Array2<f64> {
    img.mapv(|v| ((spec.background - v) / (spec.background - spec.droplet)) as f64)
}

fn moments(cov: &Array2<f64>) -> (f64, f64, f64) {
    let (mut m0, mut mx, mut my) = (0.0, 0.0, 0.0);
    for ((r, c), &v) in cov.indexed_iter() {
        m0 += v;
        mx += v * c as f64;
        my += v * r as f64;
    }
    (m0, mx / m0, my / m0)
}

fn round(h: usize, w: usize, d: f64, cx: f64, cy: f64) -> DropletSpec {
    DropletSpec {
        cx,
        cy,
        ..DropletSpec::new(Shape::Round, h, w, d)
    }
}

#[test]
fn round_drop_has_the_geometric_area_and_centre() {
    for (d, cx, cy) in [(20.0, 31.3, 29.8), (47.5, 40.0, 31.25), (8.2, 20.7, 18.1)] {
        let spec = round(64, 80, d, cx, cy);
        let img = render_ideal(&spec).unwrap();
        let (area, mx, my) = moments(&coverage(&img, &spec));
        let exact = std::f64::consts::PI * d * d / 4.0;
        // Linear one-pixel ramp: the integral is πR² + π/12; sampled on the pixel lattice the
        // sum stays within half a pixel of the geometric area.
        assert!((area - exact).abs() < 0.5, "d={d}: area {area} vs {exact}");
        assert!(
            (mx - cx).abs() < 0.01 && (my - cy).abs() < 0.01,
            "centroid ({mx}, {my})"
        );
    }
}

#[test]
fn edge_ramp_spans_exactly_one_pixel() {
    let spec = round(60, 60, 30.0, 29.37, 30.81);
    let img = render_ideal(&spec).unwrap();
    let cov = coverage(&img, &spec);
    let mut partial = 0;
    for ((r, c), &v) in cov.indexed_iter() {
        let d = ((c as f64 - spec.cx).powi(2) + (r as f64 - spec.cy).powi(2)).sqrt() - 15.0;
        if d <= -0.5 {
            assert!((v - 1.0).abs() < 1e-6, "inside pixel {r},{c} has {v}");
        } else if d >= 0.5 {
            assert!(v.abs() < 1e-6, "outside pixel {r},{c} has {v}");
        } else {
            assert!((v - (0.5 - d)).abs() < 1e-5);
            partial += 1;
        }
        assert!((-1e-6..=1.0 + 1e-6).contains(&v));
    }
    // About one ring of perimeter length 2πR of partial pixels: sharp, not jagged.
    assert!(partial > 60 && partial < 130, "{partial} partial pixels");
}

#[test]
fn tail_points_opposite_the_flight_direction() {
    for angle in [0.0f64, 30.0, 90.0, 137.0, 180.0, 271.0] {
        let mut spec = DropletSpec::new(Shape::Tail, 200, 200, 40.0);
        spec.angle_deg = angle;
        spec.cx = 100.0;
        spec.cy = 100.0;
        let img = render_ideal(&spec).unwrap();
        let (area, mx, my) = moments(&coverage(&img, &spec));
        let disc = std::f64::consts::PI * 400.0;
        assert!(area > disc * 1.1, "angle {angle}: tail adds area ({area})");
        let (dx, dy) = (mx - 100.0, my - 100.0);
        let dir = dy.atan2(dx).to_degrees();
        let expect = angle + 180.0;
        let diff = ((dir - expect).rem_euclid(360.0) + 180.0).rem_euclid(360.0) - 180.0;
        assert!(diff.abs() < 0.5, "angle {angle}: centroid direction {dir}");
        // The tail tip region: a pixel along the axis behind the drop is dark, one ahead is not.
        let t = angle.to_radians();
        let behind = (100.0 - 35.0 * t.cos(), 100.0 - 35.0 * t.sin());
        let ahead = (100.0 + 35.0 * t.cos(), 100.0 + 35.0 * t.sin());
        let at = |(x, y): (f64, f64)| img[[y.round() as usize, x.round() as usize]];
        assert!(at(behind) < 0.5 && at(ahead) > 0.85, "angle {angle}");
    }
}

#[test]
fn satellites_render_as_separate_drops_and_segment_back() {
    let spec = DropletSpec::new(Shape::Satellites, 230, 230, 60.0);
    assert_eq!(spec.satellites.len(), 2);
    let img = render_ideal(&spec).unwrap();
    let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    assert_eq!(res.components.len(), 3, "{:?}", res.components);
    assert!((res.background - spec.background).abs() < 1e-6);
    assert!((res.droplet - spec.droplet).abs() < 1e-6);
    // Pixel counts of the segmented components against the discs' areas (±5 %: lattice
    // counting of a 21-px disc fluctuates by a few per cent).
    let mut areas: Vec<f64> = res.components.iter().map(|c| c.area as f64).collect();
    areas.sort_by(|a, b| b.total_cmp(a));
    let mut expect: Vec<f64> = std::iter::once(60.0)
        .chain(spec.satellites.iter().map(|s| s.diameter))
        .map(|d| std::f64::consts::PI * d * d / 4.0)
        .collect();
    expect.sort_by(|a, b| b.total_cmp(a));
    for (a, e) in areas.iter().zip(&expect) {
        assert!((a / e - 1.0).abs() < 0.05, "area {a} vs {e}");
    }
    // The anti-aliased ideal's dark coverage matches the render's within 1 %.
    let (a_in, _, _) = moments(&coverage(&img, &spec));
    let (a_out, _, _) = moments(&coverage(&res.ideal, &spec));
    assert!(
        (a_out / a_in - 1.0).abs() < 0.01,
        "coverage {a_out} vs {a_in}"
    );
    // The whole silhouette is centred and inside the image.
    let (x0, y0, x1, y1) = spec.relative_bbox();
    assert!(spec.cy + y0 > 0.0 && spec.cy + y1 < 229.0);
    assert!((spec.cx + 0.5 * (x0 + x1) - 114.5).abs() < 1e-9);
}

#[test]
fn ideal_from_a_rendered_ideal_reproduces_it() {
    let spec = DropletSpec::new(Shape::Tail, 230, 230, 70.0);
    let img = render_ideal(&spec).unwrap();
    let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    let mad = img
        .iter()
        .zip(res.ideal.iter())
        .map(|(a, b)| (a - b).abs() as f64)
        .sum::<f64>()
        / img.len() as f64;
    assert!(mad < 2e-3, "mean abs difference {mad}");
}

#[test]
fn bright_spot_is_inside_and_gets_filled() {
    let mut spec = DropletSpec::new(Shape::Round, 120, 120, 60.0);
    spec.spot = Some(BrightSpot {
        diameter_ratio: 0.3,
        level: 0.95,
    });
    let img = render_ideal(&spec).unwrap();
    assert!((img[[60, 60]] - 0.95).abs() < 1e-6);
    assert!((img[[60, 60 + 20]] - spec.droplet).abs() < 1e-6);
    let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    assert!(res.mask[[60, 60]]);
    assert_eq!(res.components.len(), 1);
    assert!(res.filled_px > 100);
}

#[test]
fn invalid_specifications_are_errors() {
    let ok = DropletSpec::new(Shape::Round, 50, 50, 20.0);
    assert!(render_ideal(&ok).is_ok());
    let cases: Vec<(DropletSpec, &str)> = vec![
        (
            DropletSpec {
                height: 0,
                ..ok.clone()
            },
            "image size",
        ),
        (
            DropletSpec {
                width: 0,
                ..ok.clone()
            },
            "image size",
        ),
        (
            DropletSpec {
                diameter: -3.0,
                ..ok.clone()
            },
            "diameter",
        ),
        (
            DropletSpec {
                diameter: f64::NAN,
                ..ok.clone()
            },
            "diameter",
        ),
        (
            DropletSpec {
                cx: f64::NAN,
                ..ok.clone()
            },
            "centre x",
        ),
        (
            DropletSpec {
                angle_deg: f64::INFINITY,
                ..ok.clone()
            },
            "angle",
        ),
        (
            DropletSpec {
                background: 1.5,
                ..ok.clone()
            },
            "background level",
        ),
        (
            DropletSpec {
                droplet: f32::NAN,
                ..ok.clone()
            },
            "droplet level",
        ),
        (
            DropletSpec {
                satellites: vec![Satellite {
                    behind: 10.0,
                    lateral: 0.0,
                    diameter: 0.0,
                }],
                ..ok.clone()
            },
            "satellite diameter",
        ),
        (
            DropletSpec {
                shape: Shape::Tail,
                tail_width: 0.0,
                ..ok.clone()
            },
            "tail width",
        ),
        (
            DropletSpec {
                spot: Some(BrightSpot {
                    diameter_ratio: 1.2,
                    level: 0.9,
                }),
                ..ok.clone()
            },
            "spot diameter ratio",
        ),
    ];
    for (spec, name) in cases {
        match render_ideal(&spec) {
            Err(DropletError::InvalidParameter { name: n, .. }) => assert_eq!(n, name),
            other => panic!("{name}: expected an error, got {other:?}"),
        }
    }
    let mut wrong = Array2::<f32>::zeros((10, 10));
    assert!(matches!(
        render_ideal_into(&ok, &mut wrong),
        Err(DropletError::ShapeMismatch { .. })
    ));
}

#[test]
fn shape_parses_and_prints() {
    for s in Shape::ALL {
        assert_eq!(s.to_string().parse::<Shape>().unwrap(), s);
    }
    assert_eq!(" Tail ".parse::<Shape>().unwrap(), Shape::Tail);
    let err = "square".parse::<Shape>().unwrap_err().to_string();
    assert!(err.contains("square") && err.contains("round"), "{err}");
}

#[test]
fn random_droplets_are_deterministic_varied_and_inside() {
    let cfg = RandomDropletConfig::default();
    let a = DropletSpec::random(7, 3, &cfg).unwrap();
    let b = DropletSpec::random(7, 3, &cfg).unwrap();
    assert_eq!(a, b);
    assert_ne!(a, DropletSpec::random(7, 4, &cfg).unwrap());
    assert_ne!(a, DropletSpec::random(8, 3, &cfg).unwrap());
    let mut counts = [0usize; 3];
    let (mut dmin, mut dmax) = (f64::INFINITY, 0.0f64);
    for i in 0..300 {
        let s = DropletSpec::random(11, i, &cfg).unwrap();
        counts[Shape::ALL.iter().position(|&x| x == s.shape).unwrap()] += 1;
        dmin = dmin.min(s.diameter);
        dmax = dmax.max(s.diameter);
        assert!((80.0..=100.0).contains(&s.angle_deg));
        assert!((0.85..=0.95).contains(&s.background) && (0.05..=0.2).contains(&s.droplet));
        assert!(s.spot.is_none());
        match s.shape {
            Shape::Satellites => assert!((1..=3).contains(&s.satellites.len())),
            _ => assert!(s.satellites.is_empty()),
        }
        let (x0, y0, x1, y1) = s.relative_bbox();
        let fits = x1 - x0 <= 230.0 - 1.0 - 16.0 && y1 - y0 <= 230.0 - 1.0 - 16.0;
        if fits {
            assert!(
                s.cx + x0 >= 8.0 - 1e-9 && s.cx + x1 <= 221.0 + 1e-9,
                "{s:?}"
            );
            assert!(
                s.cy + y0 >= 8.0 - 1e-9 && s.cy + y1 <= 221.0 + 1e-9,
                "{s:?}"
            );
        }
        assert!(render_ideal(&s).is_ok());
    }
    assert!(counts.iter().all(|&c| c > 70), "{counts:?}");
    // 12–26 µm at 4 px/µm.
    assert!(
        dmin >= 48.0 && dmax <= 104.0 && dmin < 55.0 && dmax > 97.0,
        "{dmin}..{dmax}"
    );
}

#[test]
fn random_config_is_validated_and_serialisable() {
    let cfg = RandomDropletConfig {
        shapes: vec![],
        ..Default::default()
    };
    assert!(DropletSpec::random(1, 1, &cfg).is_err());
    let cfg = RandomDropletConfig {
        diameter_um: (30.0, 10.0),
        ..Default::default()
    };
    assert!(DropletSpec::random(1, 1, &cfg).is_err());
    let cfg = RandomDropletConfig {
        spot_probability: 1.0,
        shapes: vec![Shape::Tail],
        ..Default::default()
    };
    let s = DropletSpec::random(1, 1, &cfg).unwrap();
    assert!(s.spot.is_some() && s.shape == Shape::Tail);
    let json = serde_json::to_string(&s).unwrap();
    let back: DropletSpec = serde_json::from_str(&json).unwrap();
    assert!((back.diameter - s.diameter).abs() < 1e-9 && back.shape == s.shape);
    let (a, b) = (render_ideal(&s).unwrap(), render_ideal(&back).unwrap());
    assert!(a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() < 1e-5));
    let cj = serde_json::to_string(&cfg).unwrap();
    assert_eq!(
        serde_json::from_str::<RandomDropletConfig>(&cj).unwrap(),
        cfg
    );
}
