//! Drop finding in whole frames, on synthetic frames with a nozzle, a main drop, a ligament
//! with a head drop, a satellite and a dust speck at known places, under a vignetted backlight
//! and noise.

use dgmn_droplet::{FrameOptions, ObjectKind, analyze_frame, fit_window};
use ndarray::Array2;

const W: usize = 1024;
const H: usize = 768;

fn backlight(x: f64, y: f64) -> f64 {
    // Bright centre, falling off toward the top-left corner (as on the InkJetDroplet frames).
    let (dx, dy) = ((x - 650.0) / 900.0, (y - 450.0) / 700.0);
    0.62 * (1.0 - 0.9 * (dx * dx + dy * dy)).max(0.05)
}

fn noise(i: usize) -> f64 {
    // A cheap deterministic noise in [-0.5, 0.5).
    let mut z = (i as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z ^= z >> 31;
    z = z.wrapping_mul(0xBF58_476D_1CE4_E5B9);
    (z >> 11) as f64 / (1u64 << 53) as f64 - 0.5
}

/// Transmission at (x, y): 1 in the background.
fn scene(x: f64, y: f64, with_drops: bool) -> f64 {
    let d = |cx: f64, cy: f64| ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
    // The nozzle: a dark block at the left edge.
    if x < 120.0 && (200.0..568.0).contains(&y) {
        return 0.03;
    }
    if !with_drops {
        return 1.0;
    }
    let main = d(420.0, 380.0);
    if main < 50.0 {
        // A bright spot in the middle.
        return if main < 12.0 { 1.4 } else { 0.05 };
    }
    // A ligament from the head drop toward the main drop, and the head drop.
    if (300.0..362.0).contains(&x) && (y - 380.0).abs() < 4.0 {
        return 0.06;
    }
    if d(290.0, 380.0) < 12.0 {
        return 0.05;
    }
    if d(700.0, 360.0) < 10.0 {
        return 0.06;
    }
    // Faint dust: an object (below 0.6 of the backlight) but never as dark as a drop.
    if d(800.0, 600.0) < 5.0 {
        return 0.5;
    }
    1.0
}

fn frame(with_drops: bool) -> Array2<f32> {
    Array2::from_shape_fn((H, W), |(r, c)| {
        let (x, y) = (c as f64, r as f64);
        let v = backlight(x, y) * scene(x, y, with_drops) + 0.02 * noise(r * W + c);
        v.clamp(0.0, 1.0) as f32
    })
}

#[test]
fn finds_the_drops_and_leaves_the_nozzle_out() {
    let a = analyze_frame(&frame(true), &FrameOptions::default()).unwrap();
    let main = a.main_drop().expect("a main drop");
    assert!(
        (main.cx - 420.0).abs() < 2.0 && (main.cy - 380.0).abs() < 2.0,
        "{main:?}"
    );
    assert!((main.equivalent_diameter - 100.0).abs() < 4.0, "{main:?}");
    let near = |x: f64, y: f64| {
        a.objects
            .iter()
            .find(|o| (o.cx - x).abs() < 30.0 && (o.cy - y).abs() < 15.0)
            .unwrap_or_else(|| panic!("no object near ({x}, {y}): {:#?}", a.describe()))
    };
    assert_eq!(near(700.0, 360.0).kind, ObjectKind::Satellite);
    // The ligament and its head drop are one elongated object.
    let lig = near(315.0, 380.0);
    assert_eq!(lig.kind, ObjectKind::Ligament, "{lig:?}");
    assert!(lig.elongation > 2.5);
    assert_eq!(near(800.0, 600.0).kind, ObjectKind::Faint);
    let nozzle = a
        .objects
        .iter()
        .find(|o| o.kind == ObjectKind::Edge)
        .expect("the nozzle");
    assert!(nozzle.touches_edge && nozzle.bbox[0] == 0, "{nozzle:?}");
    // Flight from the nozzle toward the main drop: along +x.
    let f = a.flight_deg.expect("a flight direction");
    assert!(f.abs() < 5.0, "flight {f}");
    // The fit window holds the main drop and keeps off the nozzle.
    let [x0, y0, w, h] = fit_window(&a, main, 256, 512);
    assert!(x0 as f64 <= main.cx - 58.0 && (x0 + w) as f64 >= main.cx + 58.0);
    assert!(y0 as f64 <= main.cy - 58.0 && (y0 + h) as f64 >= main.cy + 58.0);
    assert!(x0 >= 120, "window {x0} overlaps the nozzle");
    // Numbered from 1 in list order, drops first.
    for (i, o) in a.objects.iter().enumerate() {
        assert_eq!(o.number, i + 1);
    }
    assert_eq!(a.objects[0].kind, ObjectKind::MainDrop);
}

#[test]
fn a_frame_with_only_the_nozzle_has_no_main_drop() {
    let a = analyze_frame(&frame(false), &FrameOptions::default()).unwrap();
    assert!(a.main.is_none(), "{:?}", a.describe());
    assert!(
        a.objects
            .iter()
            .all(|o| o.kind == ObjectKind::Edge || o.kind == ObjectKind::Faint)
    );
    assert!(a.flight_deg.is_none());
    // A dark frame and bad options are errors, not panics.
    assert!(analyze_frame(&Array2::zeros((64, 64)), &FrameOptions::default()).is_err());
    let bad = FrameOptions {
        drop_level: 0.9,
        ..FrameOptions::default()
    };
    assert!(analyze_frame(&frame(false), &bad).is_err());
    let mut nan = frame(false);
    nan[[3, 4]] = f32::NAN;
    assert!(analyze_frame(&nan, &FrameOptions::default()).is_err());
}

#[test]
fn the_label_image_numbers_every_object_and_fills_the_spot() {
    let img = frame(true);
    let a = analyze_frame(&img, &FrameOptions::default()).unwrap();
    for o in &a.objects {
        let area = a.labels.iter().filter(|&&l| l as usize == o.number).count();
        assert_eq!(area, o.area, "object {} ({:?})", o.number, o.kind);
    }
    let main = a.main_drop().unwrap();
    // The bright spot at the main drop's centre is a hole of the dark outline: filled.
    assert_eq!(a.labels[[380, 420]] as usize, main.number);
    // Just outside the drop (radius 50) is background.
    assert_eq!(a.labels[[380, 475]], 0);
    // The nozzle's pixels carry the edge object's number.
    let nozzle = a
        .objects
        .iter()
        .find(|o| o.kind == ObjectKind::Edge)
        .unwrap();
    assert_eq!(a.labels[[380, 50]] as usize, nozzle.number);
}
