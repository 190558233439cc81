//! The dataset realism test (`dgmn_measure::dataset`) on synthetic images made here, whose
//! differences are known, and (when present) on the real InkJetDroplet frames.

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;

use dgmn_droplet::gaussian_smooth;
use dgmn_measure::MeasureError;
use dgmn_measure::dataset::{
    ClassifierKind, CropPlacement, DatasetComparison, DatasetError, DatasetOptions, FeatureSet,
    LabelledImage, compare_datasets, prepare_photos, scene_stats,
};
use dgmn_measure::twosample::grouped_folds;
use ndarray::Array2;
use rand::{Rng, SeedableRng};
use rand_distr::StandardNormal;
use rand_pcg::Pcg64Mcg;

/// How a synthetic crop is made.
#[derive(Debug, Clone, Copy)]
struct Scene {
    size: usize,
    /// Backlight at the centre, and its tilt per px along x and y.
    background: f32,
    tilt: (f32, f32),
    /// Drop centre (x, y), radius (px) and level (absolute).
    centre: (f64, f64),
    radius: f64,
    level: f32,
    /// Bright spot at the drop's centre: radius (px) and level relative to the backlight.
    spot: Option<(f64, f32)>,
    /// Gaussian blur σ (px).
    blur: f64,
    /// Noise σ, and the σ (px) of the Gaussian that correlates it (0 = white).
    noise: f32,
    noise_corr: f64,
}

impl Scene {
    fn new(size: usize) -> Self {
        Scene {
            size,
            background: 0.6,
            tilt: (0.0, 0.0),
            centre: (size as f64 / 2.0, size as f64 / 2.0),
            radius: size as f64 / 4.0,
            level: 0.1,
            spot: None,
            blur: 1.2,
            noise: 0.02,
            noise_corr: 0.0,
        }
    }

    /// The noise-free backlight at a pixel.
    fn backlight(&self, r: usize, c: usize) -> f32 {
        let m = self.size as f32 / 2.0;
        self.background + self.tilt.0 * (c as f32 - m) + self.tilt.1 * (r as f32 - m)
    }

    fn render(&self, seed: u64) -> Array2<f32> {
        let n = self.size;
        // Coverage of a disc by 4×4 supersampling.
        let cover = |r: usize, c: usize, cx: f64, cy: f64, rad: f64| -> f32 {
            let mut k = 0;
            for sy in 0..4 {
                for sx in 0..4 {
                    let y = r as f64 + (sy as f64 - 1.5) / 4.0;
                    let x = c as f64 + (sx as f64 - 1.5) / 4.0;
                    k += usize::from((x - cx).powi(2) + (y - cy).powi(2) <= rad * rad);
                }
            }
            k as f32 / 16.0
        };
        let (cx, cy) = self.centre;
        let img = Array2::from_shape_fn((n, n), |(r, c)| {
            let b = self.backlight(r, c);
            let d = cover(r, c, cx, cy, self.radius);
            let mut v = b * (1.0 - d) + self.level * d;
            if let Some((rs, ls)) = self.spot {
                let s = cover(r, c, cx, cy, rs);
                v = v * (1.0 - s) + ls * b * s;
            }
            v
        });
        let img = gaussian_smooth(&img, self.blur);
        let mut rng = Pcg64Mcg::seed_from_u64(seed);
        let white = Array2::from_shape_fn((n, n), |_| rng.sample::<f32, _>(StandardNormal));
        let noise = if self.noise_corr > 0.0 {
            let s = gaussian_smooth(&white, self.noise_corr);
            // Rescale to unit variance: the sum of the squared (separable) kernel weights.
            let sigma = self.noise_corr;
            let radius = (3.0 * sigma + 0.5).floor() as i64;
            let k: Vec<f64> = (-radius..=radius)
                .map(|i| (-0.5 * (i * i) as f64 / (sigma * sigma)).exp())
                .collect();
            let total: f64 = k.iter().sum();
            let l2: f64 = k.iter().map(|v| (v / total).powi(2)).sum();
            s.mapv(|v| v / l2 as f32)
        } else {
            white
        };
        (img + noise.mapv(|v| v * self.noise)).mapv(|v| v.clamp(0.0, 1.0))
    }
}

/// `n` crops from `make(i)`, grouped `per_group` to a group when `per_group > 0`.
fn set(
    name: &str,
    n: usize,
    per_group: usize,
    make: impl Fn(usize) -> Array2<f32>,
) -> Vec<LabelledImage> {
    (0..n)
        .map(|i| LabelledImage {
            name: format!("{name}{i:03}.png"),
            image: make(i),
            group: (per_group > 0).then(|| format!("{name}-frame{}", i / per_group)),
        })
        .collect()
}

/// A scene drawn at random from the common generator of the tests (size, position, level and
/// backlight jittered), with per-group values shared by `group_seed`.
fn random_scene(size: usize, seed: u64, group_seed: u64) -> Scene {
    let mut g = Pcg64Mcg::seed_from_u64(group_seed);
    let mut r = Pcg64Mcg::seed_from_u64(seed ^ 0x5eed);
    let mut s = Scene::new(size);
    s.background = 0.6 + 0.03 * g.random::<f32>();
    s.radius = size as f64 * (0.2 + 0.06 * r.random::<f64>());
    let m = size as f64 / 2.0;
    s.centre = (
        m + 6.0 * (r.random::<f64>() - 0.5),
        m + 6.0 * (r.random::<f64>() - 0.5),
    );
    s.level = 0.08 + 0.04 * r.random::<f32>();
    s
}

fn quick() -> DatasetOptions {
    DatasetOptions {
        permutations: 19,
        repeats: 2,
        trees: 50,
        floor_splits: 3,
        ..DatasetOptions::default()
    }
}

fn auc(r: &DatasetComparison, set: FeatureSet, clf: ClassifierKind) -> f64 {
    let t = r
        .tests
        .iter()
        .find(|t| t.feature_set == set && t.classifier == clf)
        .unwrap();
    t.auc
        .unwrap_or_else(|| panic!("{set:?} × {clf:?}: {:?}", t.notes))
}

const SIZE: usize = 96;

#[test]
fn two_sets_of_one_generator_are_not_told_apart() {
    let photos = set("p", 24, 3, |i| {
        random_scene(SIZE, i as u64, 100 + (i / 3) as u64).render(i as u64)
    });
    let samples = set("s", 24, 0, |i| {
        random_scene(SIZE, 1000 + i as u64, 2000 + i as u64).render(1000 + i as u64)
    });
    let r = compare_datasets(&photos, &samples, &quick()).unwrap();
    assert_eq!(
        (r.photos.usable, r.samples.usable),
        (24, 24),
        "{:?}",
        r.skipped
    );
    assert_eq!(r.photos.groups, 8);
    assert_eq!(r.samples.groups, 24);
    for s in &r.statistics {
        assert_eq!(s.median_in_range, Some(true), "{s:?}");
    }
    for t in &r.tests {
        let a = t.auc.unwrap();
        assert!(
            (a - 0.5).abs() < 0.22,
            "{:?} × {:?}: AUC {a}",
            t.feature_set,
            t.classifier
        );
        assert!(t.floor.is_some(), "{:?}", t.notes);
    }
}

#[test]
fn noise_texture_is_told_apart_by_the_noise_features_not_the_histogram() {
    let photos = set("p", 24, 3, |i| {
        random_scene(SIZE, i as u64, 100 + (i / 3) as u64).render(i as u64)
    });
    let samples = set("s", 24, 0, |i| {
        let mut s = random_scene(SIZE, 1000 + i as u64, 2000 + i as u64);
        s.noise_corr = 1.0;
        s.render(1000 + i as u64)
    });
    let r = compare_datasets(&photos, &samples, &quick()).unwrap();
    for clf in [ClassifierKind::Logistic, ClassifierKind::Forest] {
        let n = auc(&r, FeatureSet::Noise, clf);
        assert!(n > 0.9, "noise × {clf:?}: {n}");
        // The histogram sees the texture far less (the 32 bins' peak shape moves a little
        // with it): within folds 0.62–0.78 over seeds 0–3 (pooled 0.62–0.73), p 0.05–0.25.
        let h = auc(&r, FeatureSet::Histogram, clf);
        assert!(h < n - 0.2, "histogram × {clf:?}: {h} against noise {n}");
    }
    // The statistics say why: the lag-1 correlation is out of range, the σ is not far off.
    let stat = |name: &str| r.statistics.iter().find(|s| s.statistic == name).unwrap();
    assert_eq!(stat("noise_lag1").median_in_range, Some(false));
    let sigma = stat("noise_sigma").samples.median.unwrap();
    assert!((sigma / 0.02 - 1.0).abs() < 0.05, "σ {sigma}");
}

#[test]
fn background_level_is_told_apart_by_the_histogram_not_the_noise() {
    let photos = set("p", 24, 3, |i| {
        random_scene(SIZE, i as u64, 100 + (i / 3) as u64).render(i as u64)
    });
    let samples = set("s", 24, 0, |i| {
        let mut s = random_scene(SIZE, 1000 + i as u64, 2000 + i as u64);
        s.background += 0.1;
        s.render(1000 + i as u64)
    });
    let r = compare_datasets(&photos, &samples, &quick()).unwrap();
    for clf in [ClassifierKind::Logistic, ClassifierKind::Forest] {
        let h = auc(&r, FeatureSet::Histogram, clf);
        assert!(h > 0.9, "histogram × {clf:?}: {h}");
        let b = auc(&r, FeatureSet::Blocks, clf);
        assert!(b > 0.9, "blocks × {clf:?}: {b}");
        let n = auc(&r, FeatureSet::Noise, clf);
        assert!(n < 0.75, "noise × {clf:?}: {n}");
    }
    let bg = r
        .statistics
        .iter()
        .find(|s| s.statistic == "background")
        .unwrap();
    assert_eq!(bg.median_in_range, Some(false));
    assert!(bg.ks_p_value.unwrap() < 1e-6);
}

#[test]
fn scene_stats_recover_a_known_scene() {
    let mut s = Scene::new(230);
    s.centre = (110.0, 121.0);
    s.radius = 40.0;
    s.level = 0.08;
    s.spot = Some((8.0, 0.9));
    s.tilt = (0.0008, 0.0004);
    s.blur = 1.5;
    s.noise = 0.01;
    let img = s.render(7);
    let st = scene_stats(&img).unwrap();
    eprintln!("{st:#?}");
    assert!(st.unmeasured.is_empty(), "{:?}", st.unmeasured);
    let get = |n: &str| st.get(n).unwrap();

    // The expected background statistics over the estimator's region (farther than
    // max(10, 3 × width) from the disc), from the noise-free backlight.
    let width = 2.563_103 * (1.5f64 * 1.5 + 1.0 / 12.0).sqrt();
    let margin = (3.0 * width).max(10.0);
    let mut bvals = Vec::new();
    for r in 0..230 {
        for c in 0..230 {
            let d = ((c as f64 - 110.0).powi(2) + (r as f64 - 121.0).powi(2)).sqrt() - 40.0;
            if d > margin {
                bvals.push(f64::from(s.backlight(r, c)));
            }
        }
    }
    bvals.sort_by(f64::total_cmp);
    let q = |p: f64| bvals[((bvals.len() - 1) as f64 * p).round() as usize];
    let (bg, uneven) = (q(0.5), (q(0.95) - q(0.05)) / q(0.5));

    assert!(
        (get("background") - bg).abs() < 0.004,
        "background {} vs {bg}",
        get("background")
    );
    assert!(
        (get("droplet") - 0.08).abs() < 0.005,
        "droplet {}",
        get("droplet")
    );
    // Spot: (8/40)² = 0.04 of the drop's area.
    assert!(
        (get("spot_fraction") - 0.04).abs() < 0.008,
        "spot {}",
        get("spot_fraction")
    );
    assert!(
        (get("unevenness") / uneven - 1.0).abs() < 0.15,
        "unevenness {} vs {uneven}",
        get("unevenness")
    );
    assert!(
        (get("noise_sigma") / 0.01 - 1.0).abs() < 0.06,
        "σ {}",
        get("noise_sigma")
    );
    assert!(get("noise_lag1").abs() < 0.05, "lag1 {}", get("noise_lag1"));
    assert!(get("noise_lag2").abs() < 0.05, "lag2 {}", get("noise_lag2"));
    assert!(
        (get("edge_width") / width - 1.0).abs() < 0.1,
        "edge width {} vs {width}",
        get("edge_width")
    );
    assert!(
        (get("drop_size") - 80.0).abs() < 1.6,
        "size {}",
        get("drop_size")
    );
    assert!(
        (get("aspect") - 1.0).abs() < 0.03,
        "aspect {}",
        get("aspect")
    );
    assert_eq!(get("objects"), 1.0);

    // Without a spot the fraction is 0; correlated noise shows in lag 1.
    let mut s2 = s;
    s2.spot = None;
    s2.noise_corr = 1.0;
    let st2 = scene_stats(&s2.render(8)).unwrap();
    assert_eq!(st2.spot_fraction, Some(0.0));
    assert!(st2.noise_lag1.unwrap() > 0.5, "{:?}", st2.noise_lag1);
}

#[test]
fn unmeasurable_statistics_are_none_with_a_reason() {
    // A drop filling most of a small image: no background far enough from it.
    let mut s = Scene::new(48);
    s.radius = 17.0;
    let st = scene_stats(&s.render(1)).unwrap();
    assert_eq!(st.background, None);
    assert!(
        st.reason("background")
            .unwrap()
            .contains("background pixels"),
        "{st:?}"
    );
    assert_eq!(st.noise_sigma, None);
    assert!(st.drop_size.is_some());
    // A flat image: nothing at all, with the segmentation's reason.
    let flat = scene_stats(&Array2::from_elem((64, 64), 0.5)).unwrap();
    assert!(flat.values().iter().all(Option::is_none));
}

/// A synthetic 1024×768 frame: a nozzle rectangle at the left edge, a drop at `drop` (x, y).
fn frame(drop: Option<(f64, f64)>, seed: u64) -> Array2<f32> {
    let (h, w) = (768, 1024);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let img = Array2::from_shape_fn((h, w), |(r, c)| {
        let (x, y) = (c as f64, r as f64);
        // A backlight falling off toward the corners.
        let b = 0.7 - 0.2 * (((x - 512.0) / 700.0).powi(2) + ((y - 384.0) / 700.0).powi(2));
        let nozzle = x < 140.0 && (330.0..440.0).contains(&y);
        let in_drop =
            drop.is_some_and(|(dx, dy)| (x - dx).powi(2) + (y - dy).powi(2) <= 28.0 * 28.0);
        if nozzle || in_drop { 0.05 } else { b as f32 }
    });
    let img = gaussian_smooth(&img, 1.0);
    img.mapv(|v| (v + 0.01 * rng.sample::<f32, _>(StandardNormal)).clamp(0.0, 1.0))
}

#[test]
fn a_frame_gives_its_crops_around_the_drop_off_the_nozzle() {
    let photos = vec![
        LabelledImage::new("frames/a.jpg", frame(Some((240.0, 384.0)), 1)),
        LabelledImage::new("frames/empty.jpg", frame(None, 2)),
    ];
    let p = prepare_photos(
        photos.as_slice(),
        (230, 230),
        6,
        CropPlacement::ClearOfNozzle,
        0,
    )
    .unwrap();
    assert_eq!(p.crops.len(), 6);
    assert_eq!(p.skipped.len(), 1);
    assert_eq!(p.skipped[0].name, "frames/empty.jpg");
    assert!(
        p.skipped[0].reason.contains("no main drop"),
        "{:?}",
        p.skipped
    );
    let mut windows = BTreeSet::new();
    for c in &p.crops {
        assert_eq!(c.image.dim(), (230, 230));
        assert_eq!(c.info.group, "frames/a.jpg");
        let [x0, y0, w, h] = c.info.window.unwrap();
        assert_eq!((w, h), (230, 230));
        // The drop's box [212, 268] × [356, 412] is inside, with room.
        assert!(x0 + 8 <= 212 && x0 + w >= 268 + 8, "{:?}", c.info);
        assert!(y0 + 8 <= 356 && y0 + h >= 412 + 8, "{:?}", c.info);
        // No nozzle pixel: the nozzle spans x < 140 (it could be avoided for every window).
        let nozzle_rows = 330..440;
        let overlaps = x0 < 140 && y0 < nozzle_rows.end && y0 + h > nozzle_rows.start;
        assert!(!overlaps, "window {:?} holds nozzle pixels", c.info.window);
        // The crop's darkest part is the drop, at the crop's own place.
        windows.insert((x0, y0));
    }
    assert!(windows.len() >= 3, "the shifts vary: {windows:?}");
    // Seeded: the same crops again, other crops with another seed.
    let again = prepare_photos(
        photos.as_slice(),
        (230, 230),
        6,
        CropPlacement::ClearOfNozzle,
        0,
    )
    .unwrap();
    let w0: Vec<_> = p.crops.iter().map(|c| c.info.window).collect();
    let w1: Vec<_> = again.crops.iter().map(|c| c.info.window).collect();
    assert_eq!(w0, w1);
    let other = prepare_photos(
        photos.as_slice(),
        (230, 230),
        6,
        CropPlacement::ClearOfNozzle,
        1,
    )
    .unwrap();
    let w2: Vec<_> = other.crops.iter().map(|c| c.info.window).collect();
    assert_ne!(w0, w2);
}

#[test]
fn centred_crops_follow_the_drop_wherever_the_nozzle_falls() {
    // The drop's box [212, 268] × [356, 412], centre (240, 384): a 230-px window about it spans
    // x from 97 to 153 (shift ±28), so most centred windows reach the nozzle (x < 140), which
    // the clear-of-nozzle placement avoids.
    let photos = vec![LabelledImage::new(
        "frames/a.jpg",
        frame(Some((240.0, 384.0)), 1),
    )];
    let centred =
        prepare_photos(photos.as_slice(), (230, 230), 6, CropPlacement::Centred, 0).unwrap();
    let clear = prepare_photos(
        photos.as_slice(),
        (230, 230),
        6,
        CropPlacement::ClearOfNozzle,
        0,
    )
    .unwrap();
    let mut on_nozzle = 0;
    for (c, k) in centred.crops.iter().zip(&clear.crops) {
        let [x0, y0, w, h] = c.info.window.unwrap();
        assert_eq!((w, h), (230, 230));
        // Centred on the box's centre within the shift (±230/8 = 28 px), nothing else.
        let (cx, cy) = (x0 as f64 + 115.0, y0 as f64 + 115.0);
        assert!(
            (cx - 240.0).abs() <= 28.0 && (cy - 384.0).abs() <= 28.0,
            "{:?}",
            c.info
        );
        if x0 < 140 && y0 < 440 && y0 + h > 330 {
            on_nozzle += 1;
            // The clear placement moved that window off it, the same shift drawn.
            let [kx, ..] = k.info.window.unwrap();
            assert!(kx >= 140, "{:?} against {:?}", k.info, c.info);
        } else if x0 >= 140 + 48 {
            // Farther than the clearance (48 px) from it: the same window either way.
            assert_eq!(c.info.window, k.info.window);
        }
    }
    assert!(
        on_nozzle >= 3,
        "{on_nozzle} of 6 centred windows reach the nozzle"
    );
}

#[test]
fn a_frames_crops_share_one_group_and_no_group_is_split() {
    let photos = vec![
        LabelledImage::new("a.jpg", frame(Some((300.0, 380.0)), 1)),
        LabelledImage::new("b.jpg", frame(Some((520.0, 300.0)), 2)),
        LabelledImage::new("c.jpg", frame(Some((700.0, 500.0)), 3)),
    ];
    let samples = set("s", 12, 0, |i| {
        let mut s = random_scene(230, i as u64, i as u64);
        s.noise = 0.01;
        s.render(i as u64)
    });
    let opts = DatasetOptions {
        crops_per_frame: 4,
        return_features: true,
        feature_sets: vec![FeatureSet::Histogram],
        classifiers: vec![ClassifierKind::Logistic],
        ..quick()
    };
    let r = compare_datasets(&photos, &samples, &opts).unwrap();
    assert_eq!(r.photos.measured, 12);
    assert_eq!(r.photos.groups, 3);
    let table = &r.features.as_ref().unwrap()[0];
    let mut by_frame: BTreeMap<String, BTreeSet<u64>> = BTreeMap::new();
    for (name, (&g, &l)) in table
        .names
        .iter()
        .zip(table.groups.iter().zip(&table.labels))
    {
        if !l {
            by_frame
                .entry(name.split('#').next().unwrap().to_string())
                .or_default()
                .insert(g);
        }
    }
    assert_eq!(by_frame.len(), 3);
    let ids: BTreeSet<u64> = by_frame
        .values()
        .map(|s| *s.iter().next().unwrap())
        .collect();
    assert!(by_frame.values().all(|s| s.len() == 1), "{by_frame:?}");
    assert_eq!(ids.len(), 3);
    let sample_ids: BTreeSet<u64> = table
        .groups
        .iter()
        .zip(&table.labels)
        .filter(|(_, l)| **l)
        .map(|(g, _)| *g)
        .collect();
    assert_eq!(sample_ids.len(), 12);
    assert!(sample_ids.is_disjoint(&ids));
    for seed in 0..5 {
        for f in grouped_folds(&table.labels, &table.groups, 5, seed).unwrap() {
            let train: BTreeSet<u64> = f.train.iter().map(|&i| table.groups[i]).collect();
            let test: BTreeSet<u64> = f.test.iter().map(|&i| table.groups[i]).collect();
            assert!(train.is_disjoint(&test));
        }
    }
    // Fewer than 4 photo groups: no floor, said why.
    let t = &r.tests[0];
    assert!(t.floor.is_none());
    assert!(
        t.notes.iter().any(|n| n.contains("3 group(s)")),
        "{:?}",
        t.notes
    );
}

#[test]
fn results_depend_on_the_seed_only_not_the_threads() {
    let photos = set("p", 12, 3, |i| {
        random_scene(64, i as u64, (i / 3) as u64).render(i as u64)
    });
    let samples = set("s", 12, 0, |i| {
        random_scene(64, 50 + i as u64, 50 + i as u64).render(9 + i as u64)
    });
    let opts = DatasetOptions {
        feature_sets: vec![FeatureSet::Histogram, FeatureSet::Radial],
        samples: Some(10),
        ..quick()
    };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| compare_datasets(&photos, &samples, &opts).unwrap())
    };
    let (a, b) = (run(1), run(3));
    assert_eq!(a, b);
    assert_eq!(a.samples.measured, 10);
    assert_eq!(a.samples_used.len(), 10);
    let other = compare_datasets(
        &photos,
        &samples,
        &DatasetOptions {
            seed: 3,
            ..opts.clone()
        },
    )
    .unwrap();
    assert_ne!(a.samples_used, other.samples_used);
}

fn dataset_error(r: dgmn_measure::Result<DatasetComparison>) -> DatasetError {
    match r {
        Err(MeasureError::Dataset(e)) => e,
        other => panic!("expected a dataset error, got {other:?}"),
    }
}

#[test]
fn bad_input_is_refused_by_name() {
    let img = |n: usize| random_scene(n, 1, 1).render(1);
    let ok = vec![
        LabelledImage::new("p.png", img(64)),
        LabelledImage::new("q.png", img(64)),
    ];
    let opts = quick();
    assert!(matches!(
        dataset_error(compare_datasets(&ok, &[], &opts)),
        DatasetError::Empty { side: "samples" }
    ));
    assert!(matches!(
        dataset_error(compare_datasets(&[], &ok, &opts)),
        DatasetError::Empty { side: "photos" }
    ));
    let mixed = vec![
        LabelledImage::new("a.png", img(64)),
        LabelledImage::new("odd.png", img(48)),
    ];
    let e = dataset_error(compare_datasets(&ok, &mixed, &opts));
    let msg = e.to_string();
    assert!(
        msg.contains("odd.png") && msg.contains("48×48") && msg.contains("64×64"),
        "{msg}"
    );
    let small = vec![LabelledImage::new("tiny.png", img(32))];
    let msg = dataset_error(compare_datasets(&small, &ok, &opts)).to_string();
    assert!(msg.contains("tiny.png") && msg.contains("32×32"), "{msg}");
    let sized = DatasetOptions {
        crop_size: Some(80),
        ..quick()
    };
    let msg = dataset_error(compare_datasets(&ok, &ok, &sized)).to_string();
    assert!(msg.contains("crop_size") && msg.contains("80"), "{msg}");
    let flat = vec![
        LabelledImage::new("flat1.png", Array2::from_elem((64, 64), 0.5)),
        LabelledImage::new("flat2.png", Array2::from_elem((64, 64), 0.7)),
    ];
    let msg = dataset_error(compare_datasets(&ok, &flat, &opts)).to_string();
    assert!(
        msg.contains("no samples image holds a drop") && msg.contains("flat1.png"),
        "{msg}"
    );
    let msg = dataset_error(compare_datasets(&flat, &ok, &opts)).to_string();
    assert!(msg.contains("photos") && msg.contains("flat2.png"), "{msg}");
    let mut nan = img(64);
    nan[[3, 4]] = f32::NAN;
    let msg = dataset_error(compare_datasets(
        &ok,
        &[LabelledImage::new("nan.png", nan)],
        &opts,
    ))
    .to_string();
    assert!(msg.contains("nan.png"), "{msg}");
    for bad in [
        DatasetOptions {
            folds: 1,
            ..quick()
        },
        DatasetOptions {
            repeats: 0,
            ..quick()
        },
        DatasetOptions {
            feature_sets: vec![],
            ..quick()
        },
        DatasetOptions {
            logistic_c: f64::NAN,
            ..quick()
        },
        DatasetOptions {
            samples: Some(0),
            ..quick()
        },
    ] {
        assert!(matches!(
            dataset_error(compare_datasets(&ok, &ok, &bad)),
            DatasetError::InvalidOption { .. }
        ));
    }
}

/// The real frames' folder (`DGMN_DROPLETS` or `../shared/droplets` beside the repository).
fn frames_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("DGMN_DROPLETS")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/droplets")
        })
        .join("frames");
    if dir.is_dir() {
        Some(dir)
    } else {
        eprintln!(
            "SKIPPED: real frames not found at {} (set DGMN_DROPLETS)",
            dir.display()
        );
        None
    }
}

#[test]
#[cfg_attr(
    not(dgmn_frames),
    ignore = "real frames not found at ../shared/droplets/frames or $DGMN_DROPLETS/frames (see build.rs)"
)]
fn real_frames_against_real_frames_stay_within_the_floor() {
    let Some(dir) = frames_dir() else {
        return;
    };
    // DropletDynamics/InkJetDroplet by Alireza Hashemi, EUPL-1.2.
    let files = dgmn_io::list_images(&dir).unwrap();
    assert_eq!(files.len(), 8, "{files:?}");
    let frames: Vec<LabelledImage> = files
        .iter()
        .map(|f| {
            LabelledImage::new(
                f.to_string_lossy().into_owned(),
                dgmn_io::read_gray(dir.join(f)).unwrap(),
            )
        })
        .collect();
    // Frames 0, 2, 4, 6 are the photos (cut by the comparison); the crops of 1, 3, 5, 7 the
    // samples (cut here), each crop in its frame's group: photos-vs-photos split 4/4 by frame.
    let (a, b): (Vec<_>, Vec<_>) = frames
        .iter()
        .cloned()
        .enumerate()
        .partition(|(i, _)| i % 2 == 0);
    let photos: Vec<LabelledImage> = a.into_iter().map(|(_, f)| f).collect();
    let other: Vec<LabelledImage> = b.into_iter().map(|(_, f)| f).collect();
    let cut = prepare_photos(other.as_slice(), (230, 230), 6, CropPlacement::Centred, 99).unwrap();
    assert!(cut.skipped.is_empty(), "{:?}", cut.skipped);
    let samples: Vec<LabelledImage> = cut
        .crops
        .into_iter()
        .map(|c| LabelledImage {
            name: c.info.name,
            image: c.image,
            group: Some(c.info.group),
        })
        .collect();
    let opts = DatasetOptions {
        permutations: 0,
        repeats: 2,
        trees: 50,
        ..DatasetOptions::default()
    };
    let r = compare_datasets(&photos, &samples, &opts).unwrap();
    eprintln!("{}", r.text_tables());
    assert_eq!((r.photos.groups, r.samples.groups), (4, 4));
    // The floor of this very design: all eight frames' crops, split 4/4 by frame (10 seeded
    // splits): the comparison above is one such split, so it must look like one.
    let all = compare_datasets(
        &frames,
        &samples[..2],
        &DatasetOptions {
            floor_splits: 10,
            ..opts.clone()
        },
    )
    .unwrap();
    eprintln!("{}", all.text_tables());
    for (t, f) in r.tests.iter().zip(&all.tests) {
        assert_eq!((t.feature_set, t.classifier), (f.feature_set, f.classifier));
        let (auc, f) = (t.auc.unwrap(), f.floor.as_ref().unwrap());
        assert_eq!(f.halves, [4, 4]);
        assert!(
            (auc - f.mean).abs() <= 2.0 * f.sd,
            "{:?} × {:?}: AUC {auc:.3} outside the floor {:.3} ± 2 × {:.3}",
            t.feature_set,
            t.classifier,
            f.mean,
            f.sd,
        );
    }
}

#[test]
fn samples_in_the_photos_groups_are_kept_with_them_and_not_permuted() {
    // Real crops of the photos' own frames (a real-vs-real check with a groups file): every
    // group holds both labels, so the folds keep them together and no permutation is possible.
    let photos = set("p", 12, 3, |i| {
        random_scene(64, i as u64, (i / 3) as u64).render(i as u64)
    });
    let mut samples = set("s", 8, 2, |i| {
        random_scene(64, 70 + i as u64, 70 + i as u64).render(70 + i as u64)
    });
    for s in &mut samples {
        s.group = s.group.as_ref().map(|g| g.replace("s-", "p-"));
    }
    let opts = DatasetOptions {
        feature_sets: vec![FeatureSet::Histogram],
        ..quick()
    };
    let r = compare_datasets(&photos, &samples, &opts).unwrap();
    assert_eq!(r.photos.groups, 4);
    for t in &r.tests {
        assert_eq!(t.mixed_groups, 4, "{t:?}");
        assert!(t.auc.is_some() && t.p_value.is_none(), "{t:?}");
        assert!(
            t.notes.iter().any(|n| n.contains("no p-value")),
            "{:?}",
            t.notes
        );
    }
    // Groups are compared by their last path component.
    assert_eq!(
        dgmn_measure::dataset::group_key("small_samples/a.jpg"),
        "a.jpg"
    );
}
