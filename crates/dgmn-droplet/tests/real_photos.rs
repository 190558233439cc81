//! `ideal_from_real` on the nine real photographs of `../shared/droplets` (GitHub
//! `DropletDynamics/InkJetDroplet` by Alireza Hashemi, EUPL-1.2; cropped). Skipped with a
//! message when the folder is absent.

mod common;

use dgmn_droplet::{SegmentOptions, gaussian_smooth, ideal_from_real};
use ndarray::Array2;

/// Expected number of droplet components per photograph, judged by eye on the photographs
/// and on the segmentation panels (`cargo run -p dgmn-droplet --example panels`):
/// x5 has a ligament stub cut by the left border; x8 a second drop; x9 a second drop touching
/// the main one (their dark outlines merge in the photograph) and a drop cut by the left border.
const EXPECTED_COMPONENTS: [usize; 9] = [1, 1, 1, 1, 2, 1, 1, 2, 2];

/// Blob bounding-box heights (px) from `MANIFEST.tsv` (`blob_bbox_px`, width×height).
fn manifest_heights(dir: &std::path::Path) -> Vec<usize> {
    let text = std::fs::read_to_string(dir.join("MANIFEST.tsv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| {
            let bbox = l.split('\t').nth(3).unwrap();
            bbox.split('x').nth(1).unwrap().trim().parse().unwrap()
        })
        .collect()
}

/// Background pixels not reachable from the border through background (4-connected) = holes.
fn count_holes(mask: &Array2<bool>) -> usize {
    let (h, w) = mask.dim();
    let mut seen = Array2::from_elem((h, w), false);
    let mut stack = Vec::new();
    for r in 0..h {
        for c in 0..w {
            if (r == 0 || c == 0 || r == h - 1 || c == w - 1) && !mask[[r, c]] {
                seen[[r, c]] = true;
                stack.push((r, c));
            }
        }
    }
    while let Some((r, c)) = stack.pop() {
        let nbrs = [
            (r.wrapping_sub(1), c),
            (r + 1, c),
            (r, c.wrapping_sub(1)),
            (r, c + 1),
        ];
        for (rr, cc) in nbrs {
            if rr < h && cc < w && !mask[[rr, cc]] && !seen[[rr, cc]] {
                seen[[rr, cc]] = true;
                stack.push((rr, cc));
            }
        }
    }
    ndarray::Zip::from(mask)
        .and(&seen)
        .fold(0, |n, &m, &s| n + usize::from(!m && !s))
}

fn median(mut v: Vec<f32>) -> f32 {
    v.sort_by(f32::total_cmp);
    v[v.len() / 2]
}

#[test]
#[cfg_attr(
    not(dgmn_photos),
    ignore = "real photographs not found at ../shared/droplets or $DGMN_DROPLETS (see build.rs)"
)]
fn ideal_from_real_segments_the_nine_photographs() {
    let Some(dir) = common::photos_dir("ideal_from_real on real photographs") else {
        return;
    };
    let heights = manifest_heights(&dir);
    // The paper's ideal (flat background, spot filled dark): the segmentation itself.
    let opts = SegmentOptions::paper();
    for i in 1..=9 {
        let name = format!("x{i}");
        let img = dgmn_io::read_gray(dir.join(format!("{name}.png"))).unwrap();
        let res = ideal_from_real(&img, &opts).unwrap();
        let main = &res.components[0];
        eprintln!(
            "{name}: threshold {:.3}, background {:.3}, droplet {:.3}, filled {} px, components {:?}",
            res.threshold,
            res.background,
            res.droplet,
            res.filled_px,
            res.components
                .iter()
                .map(|c| (c.area, c.bbox))
                .collect::<Vec<_>>()
        );

        // One filled region per visible drop, no holes anywhere.
        assert_eq!(res.components.len(), EXPECTED_COMPONENTS[i - 1], "{name}");
        assert_eq!(count_holes(&res.mask), 0, "{name}: mask has holes");

        // Size: the main drop's height matches the manifest's blob box (±3 px), and its
        // equivalent diameter is plausible (x2 is the small ~26 px satellite).
        let height = main.bbox[2] - main.bbox[0];
        assert!(
            height.abs_diff(heights[i - 1]) <= 3,
            "{name}: height {height} vs manifest {}",
            heights[i - 1]
        );
        let d = main.equivalent_diameter();
        if i == 2 {
            assert!((22.0..32.0).contains(&d), "{name}: diameter {d}");
        } else {
            assert!((85.0..150.0).contains(&d), "{name}: diameter {d}");
        }

        // The bright central spot: the brightest smoothed pixel in the middle of the main
        // drop's box is brighter than the threshold (a spot exists) and inside the mask.
        let sm = gaussian_smooth(&img, 1.0);
        let [r0, c0, r1, c1] = main.bbox;
        let (qr, qc) = ((r1 - r0) / 4, (c1 - c0) / 4);
        let mut best = (f32::NEG_INFINITY, 0, 0);
        for r in r0 + qr..r1 - qr {
            for c in c0 + qc..c1 - qc {
                if sm[[r, c]] > best.0 {
                    best = (sm[[r, c]], r, c);
                }
            }
        }
        assert!(best.0 > res.threshold, "{name}: no bright spot found");
        assert!(res.mask[[best.1, best.2]], "{name}: bright spot not filled");
        assert!(res.filled_px >= 20, "{name}: filled {}", res.filled_px);

        // Levels: the background is the median of the photograph's border (±0.03), the
        // droplet level is dark, and the ideal uses only values between the two.
        let (h, w) = img.dim();
        let border: Vec<f32> = img
            .indexed_iter()
            .filter(|((r, c), _)| *r < 5 || *c < 5 || *r >= h - 5 || *c >= w - 5)
            .filter(|((r, c), _)| !res.mask[[*r, *c]])
            .map(|(_, &v)| v)
            .collect();
        let border_median = median(border);
        assert!(
            (res.background - border_median).abs() < 0.03,
            "{name}: background {} vs border median {border_median}",
            res.background
        );
        assert!(
            res.droplet < 0.15 && res.background - res.droplet > 0.35,
            "{name}"
        );
        for &v in res.ideal.iter() {
            assert!(v >= res.droplet - 1e-6 && v <= res.background + 1e-6);
        }
        // Mask and ideal agree: a mask pixel is at least half dark.
        let mid = 0.5 * (res.background + res.droplet);
        for (m, &v) in res.mask.iter().zip(res.ideal.iter()) {
            assert_eq!(*m, v <= mid + 1e-6, "{name}: mask and ideal disagree");
        }
    }
}

/// The photo options on the photographs: a backlight that varies across the frame, the spot
/// kept, and a rim ring found just outside the outline on the large drops.
#[test]
#[cfg_attr(
    not(dgmn_photos),
    ignore = "real photographs not found at ../shared/droplets or $DGMN_DROPLETS (see build.rs)"
)]
fn photo_ideal_keeps_backlight_spot_and_rim() {
    let Some(dir) = common::photos_dir("photo ideal on real photographs") else {
        return;
    };
    let mut rims = 0;
    for i in 1..=9 {
        let name = format!("x{i}");
        let img = dgmn_io::read_gray(dir.join(format!("{name}.png"))).unwrap();
        let res = ideal_from_real(&img, &SegmentOptions::default()).unwrap();
        let un = res.backlight.unevenness();
        eprintln!(
            "{name}: backlight deg {} unevenness {:.3} resid {:.4}, τ_d {:.3}, edge {:.2} px, spot {:?}, rim {:?}",
            res.backlight.degree,
            un,
            res.backlight.residual_sigma,
            res.transmission,
            res.edge_width_px,
            res.spot
                .as_ref()
                .map(|s| (s.area_px, s.transmission, s.peak)),
            res.rim
                .as_ref()
                .map(|r| (r.peak_excess, r.peak_offset_px, r.width_px))
        );
        assert_eq!(res.backlight.degree, 2, "{name}");
        // The photographs' backlight changes by 10-40 % across the frame (measured by eye on
        // the corners); a flat field would be 0.
        assert!((0.08..0.5).contains(&un), "{name}: unevenness {un}");
        // Residual of the field ≈ the photographs' noise (≈ 0.009-0.010).
        assert!(res.backlight.residual_sigma < 0.02, "{name}");
        assert!(
            res.edge_width_px > 1.0 && res.edge_width_px < 12.0,
            "{name}"
        );
        if i != 2 {
            let spot = res.spot.as_ref().expect("the large drops have a spot");
            assert!(spot.peak > 1.2, "{name}: spot peak {}", spot.peak);
            // The ideal keeps the spot brighter than the backlight somewhere inside the drop.
            let inside_max = res
                .ideal
                .iter()
                .zip(res.mask.iter())
                .filter(|(_, m)| **m)
                .map(|(v, _)| *v)
                .fold(0f32, f32::max);
            assert!(inside_max > res.background, "{name}");
        }
        if let Some(rim) = &res.rim {
            rims += 1;
            assert!(rim.peak_excess > 0.005 && rim.peak_excess < 0.2, "{name}");
            assert!(
                rim.peak_offset_px > 1.0 && rim.peak_offset_px < 20.0,
                "{name}"
            );
        }
    }
    assert!(rims >= 5, "a rim on only {rims} of 9 photographs");
}
