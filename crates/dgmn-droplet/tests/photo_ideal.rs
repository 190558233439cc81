//! The photo ideal on a synthetic photograph whose truth is known: a backlight field, a dark
//! droplet with a bright spot and a rim ring, lightly blurred and noisy. Also the bad inputs:
//! a uniform image, an inverted photograph, a droplet cut by the border, two droplets.

use dgmn_droplet::{
    Backlight, RimMode, SegmentOptions, SpotMode, gaussian_smooth, ideal_from_real,
};
use ndarray::Array2;

const N: usize = 200;

fn backlight(r: usize, c: usize) -> f64 {
    let (u, v) = ((c as f64 - 99.5) / 100.0, (r as f64 - 99.5) / 100.0);
    0.6 + 0.08 * u + 0.04 * v - 0.06 * (u * u + v * v)
}

/// Transmission: droplet 0.06 within radius 40 around (95, 105), a spot of 1.4 within radius
/// 12, a rim of +6 % between 2 and 5 px outside the outline.
fn photo(noise: f32) -> Array2<f32> {
    let sharp = Array2::from_shape_fn((N, N), |(r, c)| {
        let d = ((r as f64 - 95.0).powi(2) + (c as f64 - 105.0).powi(2)).sqrt();
        let tau = if d < 12.0 {
            1.4
        } else if d < 40.0 {
            0.06
        } else if d < 45.0 && d > 42.0 {
            1.06
        } else {
            1.0
        };
        (backlight(r, c) * tau) as f32
    });
    let mut img = gaussian_smooth(&sharp, 1.2);
    let mut s = 12345u64;
    for v in img.iter_mut() {
        let mut z = -6.0f32;
        for _ in 0..12 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            z += (s >> 40) as f32 / (1u64 << 24) as f32;
        }
        *v += noise * z;
    }
    img
}

#[test]
fn backlight_spot_and_rim_of_a_known_photograph() {
    let img = photo(0.008);
    let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    // The field: within 1 % of the truth over the whole frame (also under the droplet).
    let mut worst = 0f64;
    for ((r, c), &b) in res.backlight.field.indexed_iter() {
        worst = worst.max((f64::from(b) / backlight(r, c) - 1.0).abs());
    }
    assert!(worst < 0.01, "backlight error {worst}");
    assert_eq!(res.backlight.degree, 2);
    // The droplet's transmission.
    assert!(
        (res.transmission - 0.06).abs() < 0.02,
        "τ_d {}",
        res.transmission
    );
    // The spot: its area (π 12² ≈ 452 px, the threshold contour of a blurred disc) and level.
    let spot = res.spot.as_ref().expect("a spot");
    assert!((300..600).contains(&spot.area_px), "{spot:?}");
    assert!(spot.peak > 1.2 && spot.peak < 1.5, "{spot:?}");
    // The ideal keeps the spot bright at the centre and the droplet dark around it.
    let centre = res.ideal[[95, 105]] / res.backlight.field[[95, 105]];
    let annulus = res.ideal[[95, 105 + 28]] / res.backlight.field[[95, 105 + 28]];
    assert!(centre > 1.2, "spot in the ideal {centre}");
    assert!(annulus < 0.1, "droplet in the ideal {annulus}");
    // The rim: found, about 3.5 px outside the outline, a few per cent high.
    let rim = res.rim.as_ref().expect("a rim");
    assert!((1.5..6.0).contains(&rim.peak_offset_px), "{rim:?}");
    assert!((0.015..0.07).contains(&rim.peak_excess), "{rim:?}");
    // Without the options: the paper's ideal.
    let paper = ideal_from_real(&img, &SegmentOptions::paper()).unwrap();
    assert!(paper.spot.is_none() && paper.rim.is_none());
    assert_eq!(paper.backlight.degree, 0);
    assert!(paper.ideal[[95, 105]] < 0.2);
    // Level mode paints the spot at its median level.
    let level = ideal_from_real(
        &img,
        &SegmentOptions {
            spot: SpotMode::Level,
            rim: RimMode::None,
            backlight: Backlight::Flat,
            ..SegmentOptions::default()
        },
    )
    .unwrap();
    assert!(level.rim.is_none());
    let s = level.spot.unwrap();
    assert!((level.ideal[[95, 105]] / level.background - s.transmission).abs() < 0.05);
}

#[test]
fn no_rim_is_found_where_there_is_none() {
    let clean = Array2::from_shape_fn((N, N), |(r, c)| {
        let d = ((r as f64 - 100.0).powi(2) + (c as f64 - 100.0).powi(2)).sqrt();
        (backlight(r, c) * if d < 40.0 { 0.06 } else { 1.0 }) as f32
    });
    let img = gaussian_smooth(&clean, 6.0);
    let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
    assert!(res.rim.is_none(), "{:?}", res.rim);
    assert!(res.spot.is_none(), "{:?}", res.spot);
}

#[test]
fn bad_photographs_are_clear_errors_or_documented_choices() {
    // Uniform: no droplet.
    let flat = Array2::from_elem((64, 64), 0.6f32);
    let e = ideal_from_real(&flat, &SegmentOptions::default()).unwrap_err();
    assert!(e.to_string().contains("flat"), "{e}");
    // Inverted (bright droplet on a dark field): refused with the reason.
    let inv = photo(0.0).mapv(|v| 1.0 - v);
    let e = ideal_from_real(&inv, &SegmentOptions::default()).unwrap_err();
    assert!(e.to_string().contains("invert"), "{e}");
    // A droplet cut by the border: kept, with a note.
    let cut = Array2::from_shape_fn((N, N), |(r, c)| {
        let d = ((r as f64 - 100.0).powi(2) + (c as f64 - 5.0).powi(2)).sqrt();
        if d < 40.0 { 0.05 } else { 0.7 }
    });
    let res = ideal_from_real(&cut, &SegmentOptions::default()).unwrap();
    assert!(res.components[0].touches_border);
    assert!(
        res.notes.iter().any(|n| n.contains("border")),
        "{:?}",
        res.notes
    );
    // Two droplets: both kept, largest first.
    let two = Array2::from_shape_fn((N, N), |(r, c)| {
        let d1 = ((r as f64 - 100.0).powi(2) + (c as f64 - 60.0).powi(2)).sqrt();
        let d2 = ((r as f64 - 100.0).powi(2) + (c as f64 - 150.0).powi(2)).sqrt();
        if d1 < 30.0 || d2 < 15.0 { 0.05 } else { 0.7 }
    });
    let res = ideal_from_real(&two, &SegmentOptions::default()).unwrap();
    assert_eq!(res.components.len(), 2);
    assert!(res.components[0].area > res.components[1].area);
}
