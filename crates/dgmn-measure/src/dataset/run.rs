//! [`compare_datasets_with`]: measure both sets, compare the statistics, run the classifier
//! tests and their floors.

use std::collections::{BTreeMap, BTreeSet};

use ndarray::Array2;
use rand::Rng;
use rayon::prelude::*;

use super::scene::{self, Measurement, SceneStats};
use super::{
    ClassifierComparison, ClassifierKind, DatasetComparison, DatasetError, DatasetOptions,
    FeatureSet, FeatureTable, Floor, ImageSource, LabelledImage, SideCounts, Skipped,
    StatisticComparison, Summary, UnmeasuredIn, crops, features, prepare_photos,
};
use crate::Result;
use crate::twosample::{
    Classifier, ClassifierTestOptions, LogisticRegression, RandomForest, classifier_test_with,
    ks_2samp, rng_for, sub_seed,
};

/// The stream of [`sub_seed`] of the floor's split `j` of the photo groups.
pub const FLOOR_STREAM: u64 = 0x0066_6c6f_6f72; // "floor"

/// One image's measurement and its feature vectors (one per set).
type Measured = (Measurement, Vec<Vec<f64>>);

/// A measured image of either side.
struct Row {
    name: String,
    label: bool,
    group: u64,
    stats: SceneStats,
    features: Vec<Vec<f64>>,
}

fn measure_all(images: &[&Array2<f32>], sets: &[FeatureSet]) -> Vec<Result<Measured>> {
    images
        .par_iter()
        .map(|img| {
            let m = scene::measure(img)?;
            let f = sets
                .iter()
                .map(|&s| features::features(s, img, &m))
                .collect();
            Ok((m, f))
        })
        .collect()
}

/// [`compare_datasets_with`] on images in memory, without progress reports.
///
/// # Errors
/// As [`compare_datasets_with`].
pub fn compare_datasets(
    photos: &[LabelledImage],
    samples: &[LabelledImage],
    opts: &DatasetOptions,
) -> Result<DatasetComparison> {
    compare_datasets_with(photos, samples, opts, &|_| {})
}

fn skip(side: &str, name: String, reason: String) -> Skipped {
    Skipped {
        side: side.into(),
        name,
        reason,
    }
}

/// Compares `photos` (crops or whole frames) with `samples` (see the module docs); `progress`
/// is told each stage in words. Images that cannot be read are left out and listed in
/// [`DatasetComparison::skipped`] with the reader's message.
///
/// # Errors
/// Invalid options; an empty set; samples of mixed sizes or of another size than
/// `crop_size` (naming the odd image and both sizes); a photo smaller than the crop; no photo
/// crop left (every photo unreadable or every frame without a drop) or no usable photo or
/// sample (no drop found anywhere), naming the first images and why.
pub fn compare_datasets_with<P, S>(
    photos: &P,
    samples: &S,
    opts: &DatasetOptions,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<DatasetComparison>
where
    P: ImageSource + ?Sized,
    S: ImageSource + ?Sized,
{
    opts.validate()?;
    if samples.is_empty() {
        return Err(DatasetError::Empty { side: "samples" }.into());
    }
    if photos.is_empty() {
        return Err(DatasetError::Empty { side: "photos" }.into());
    }
    let mut skipped = Vec::new();
    let sizes: Vec<Result<(usize, usize), String>> = (0..samples.len())
        .into_par_iter()
        .map(|i| samples.size(i))
        .collect();
    let mut readable = Vec::new();
    for (i, s) in sizes.into_iter().enumerate() {
        match s {
            Ok(d) => readable.push((i, d)),
            Err(e) => skipped.push(skip("samples", samples.name(i), format!("unreadable: {e}"))),
        }
    }
    let Some(&(first, size)) = readable.first() else {
        return Err(DatasetError::NothingMeasurable {
            side: "samples",
            detail: first_reasons(&skipped),
        }
        .into());
    };
    if let Some(&(odd, d)) = readable.iter().find(|(_, d)| *d != size) {
        return Err(DatasetError::MixedSizes {
            side: "samples",
            name: samples.name(odd),
            size: d,
            first: samples.name(first),
            expected: size,
        }
        .into());
    }
    if let Some(s) = opts.crop_size
        && (s, s) != size
    {
        return Err(DatasetError::InvalidOption {
            name: "crop_size",
            reason: format!(
                "{s} px, but the samples are {}×{} ({}): photos are cut to the samples' size",
                size.1,
                size.0,
                samples.name(first)
            ),
        }
        .into());
    }
    let sets = &opts.feature_sets;

    progress(&format!(
        "reading {} photo(s) and cutting crops",
        photos.len()
    ));
    let prepared = prepare_photos(
        photos,
        size,
        opts.crops_per_frame,
        opts.crop_placement,
        opts.seed,
    )?;
    skipped.extend(prepared.skipped);
    if prepared.crops.is_empty() {
        return Err(DatasetError::NothingMeasurable {
            side: "photos",
            detail: first_reasons(&skipped),
        }
        .into());
    }

    progress(&format!("measuring {} photo crop(s)", prepared.crops.len()));
    let imgs: Vec<&Array2<f32>> = prepared.crops.iter().map(|c| &c.image).collect();
    // Group ids: named groups (a photo's, or a sample's when the caller names it) by their
    // last path component, in one namespace; unnamed samples get ids of their own.
    let mut named: BTreeMap<String, u64> = BTreeMap::new();
    let mut group_id = |g: &str| -> u64 {
        let n = named.len() as u64;
        *named.entry(group_key(g).to_string()).or_insert(n)
    };
    let mut rows: Vec<Row> = Vec::new();
    for (c, m) in prepared.crops.iter().zip(measure_all(&imgs, sets)) {
        match m {
            Ok((m, f)) if m.no_droplet.is_none() => rows.push(Row {
                name: c.info.name.clone(),
                label: false,
                group: group_id(&c.info.group),
                stats: m.stats,
                features: f,
            }),
            Ok((m, _)) => skipped.push(skip(
                "photos",
                c.info.name.clone(),
                m.no_droplet.unwrap_or_default(),
            )),
            Err(e) => skipped.push(skip("photos", c.info.name.clone(), e.to_string())),
        }
    }
    let usable_photos = rows.len();
    if usable_photos == 0 {
        return Err(DatasetError::NothingMeasurable {
            side: "photos",
            detail: first_reasons(&skipped),
        }
        .into());
    }

    // Samples: the readable ones in a seeded order, measured until enough are usable.
    let wanted = opts.samples.unwrap_or(usable_photos).min(readable.len());
    progress(&format!(
        "measuring {wanted} of {} sample(s)",
        samples.len()
    ));
    let order: Vec<usize> = crops::sample_order(readable.len(), opts.seed)
        .into_iter()
        .map(|k| readable[k].0)
        .collect();
    let mut taken: Vec<(usize, Row)> = Vec::new();
    let (mut next, mut measured) = (0usize, Vec::new());
    while taken.len() < wanted && next < order.len() {
        let batch: Vec<usize> =
            order[next..(next + wanted - taken.len()).min(order.len())].to_vec();
        next += batch.len();
        let loaded: Vec<Result<Measured, String>> = batch
            .par_iter()
            .map(|&i| {
                let img = samples.load(i).map_err(|e| format!("unreadable: {e}"))?;
                if img.dim() != size {
                    return Err(format!(
                        "{}×{} (width×height) when read, but its header and the other samples \
                         say {}×{}",
                        img.ncols(),
                        img.nrows(),
                        size.1,
                        size.0
                    ));
                }
                let m = scene::measure(&img).map_err(|e| e.to_string())?;
                let f = sets
                    .iter()
                    .map(|&s| features::features(s, &img, &m))
                    .collect();
                Ok((m, f))
            })
            .collect();
        for (&i, m) in batch.iter().zip(loaded) {
            measured.push(i);
            let group = match samples.group(i) {
                Some(g) => group_id(&g),
                None => (1u64 << 40) + i as u64,
            };
            match m {
                Ok((m, f)) if m.no_droplet.is_none() => taken.push((
                    i,
                    Row {
                        name: samples.name(i),
                        label: true,
                        group,
                        stats: m.stats,
                        features: f,
                    },
                )),
                Ok((m, _)) => skipped.push(skip(
                    "samples",
                    samples.name(i),
                    m.no_droplet.unwrap_or_default(),
                )),
                Err(e) => skipped.push(skip("samples", samples.name(i), e)),
            }
        }
    }
    if taken.is_empty() {
        return Err(DatasetError::NothingMeasurable {
            side: "samples",
            detail: first_reasons(&skipped),
        }
        .into());
    }
    taken.sort_by_key(|(i, _)| *i);
    measured.sort_unstable();
    let samples_used: Vec<String> = taken.iter().map(|(_, r)| r.name.clone()).collect();
    let usable_samples = taken.len();
    rows.extend(taken.into_iter().map(|(_, r)| r));

    let statistics = statistics(&rows);
    let unmeasured: Vec<UnmeasuredIn> = rows
        .iter()
        .flat_map(|r| {
            r.stats.unmeasured.iter().map(|u| UnmeasuredIn {
                side: if r.label { "samples" } else { "photos" }.into(),
                name: r.name.clone(),
                what: u.clone(),
            })
        })
        .collect();
    let mut tests = Vec::new();
    for (k, &set) in sets.iter().enumerate() {
        for &clf in &opts.classifiers {
            progress(&format!(
                "testing {} features with {}",
                set.name(),
                clf.name()
            ));
            tests.push(classifier_comparison(&rows, k, set, clf, opts));
        }
    }
    let features = opts.return_features.then(|| {
        sets.iter()
            .enumerate()
            .map(|(k, &set)| FeatureTable {
                feature_set: set,
                columns: set.columns(),
                rows: rows.iter().map(|r| r.features[k].clone()).collect(),
                labels: rows.iter().map(|r| r.label).collect(),
                groups: rows.iter().map(|r| r.group).collect(),
                names: rows.iter().map(|r| r.name.clone()).collect(),
            })
            .collect()
    });
    let count_groups = |label: bool| {
        rows.iter()
            .filter(|r| r.label == label)
            .map(|r| r.group)
            .collect::<BTreeSet<u64>>()
            .len()
    };
    Ok(DatasetComparison {
        crop_size: [size.0, size.1],
        photos: SideCounts {
            inputs: photos.len(),
            measured: prepared.crops.len(),
            usable: usable_photos,
            groups: count_groups(false),
        },
        samples: SideCounts {
            inputs: samples.len(),
            measured: measured.len(),
            usable: usable_samples,
            groups: count_groups(true),
        },
        statistics,
        tests,
        skipped,
        unmeasured,
        photo_crops: prepared.crops.into_iter().map(|c| c.info).collect(),
        samples_used,
        options: opts.clone(),
        features,
    })
}

/// The key a group is compared by: its last path component (`small_samples/a.jpg` is the group
/// of the frame `a.jpg`).
pub fn group_key(group: &str) -> &str {
    group.rsplit(['/', '\\']).next().unwrap_or(group)
}

/// The first three skipped images and their reasons, for an error message.
fn first_reasons(skipped: &[Skipped]) -> String {
    if skipped.is_empty() {
        return "no image".into();
    }
    let mut s: Vec<String> = skipped
        .iter()
        .take(3)
        .map(|k| format!("{}: {}", k.name, k.reason))
        .collect();
    if skipped.len() > 3 {
        s.push(format!("and {} more", skipped.len() - 3));
    }
    s.join("; ")
}

fn statistics(rows: &[Row]) -> Vec<StatisticComparison> {
    SceneStats::NAMES
        .iter()
        .enumerate()
        .map(|(k, name)| {
            let side = |label: bool| -> (Vec<f64>, usize) {
                let mut v = Vec::new();
                let mut missing = 0;
                for r in rows.iter().filter(|r| r.label == label) {
                    match r.stats.values()[k] {
                        Some(x) if x.is_finite() => v.push(x),
                        _ => missing += 1,
                    }
                }
                (v, missing)
            };
            let ((p, pm), (s, sm)) = (side(false), side(true));
            let ks = ks_2samp(&p, &s).ok();
            let (ps, ss) = (Summary::of(&p), Summary::of(&s));
            let in_range = match (ps.p5, ps.p95, ss.median) {
                (Some(lo), Some(hi), Some(m)) => Some(m >= lo && m <= hi),
                _ => None,
            };
            StatisticComparison {
                statistic: (*name).to_string(),
                photos: ps,
                samples: ss,
                ks_statistic: ks.map(|k| k.statistic),
                ks_p_value: ks.map(|k| k.p_value),
                median_in_range: in_range,
                unmeasured_photos: pm,
                unmeasured_samples: sm,
            }
        })
        .collect()
}

fn classifier_of(kind: ClassifierKind, opts: &DatasetOptions) -> Classifier {
    match kind {
        ClassifierKind::Logistic => Classifier::Logistic(LogisticRegression {
            c: opts.logistic_c,
            ..LogisticRegression::default()
        }),
        ClassifierKind::Forest => Classifier::Forest(RandomForest {
            trees: opts.trees,
            ..RandomForest::default()
        }),
    }
}

/// The test of feature set `k` (`set`) with `kind` on the rows whose values are all finite.
fn classifier_comparison(
    rows: &[Row],
    k: usize,
    set: FeatureSet,
    kind: ClassifierKind,
    opts: &DatasetOptions,
) -> ClassifierComparison {
    let used: Vec<&Row> = rows
        .iter()
        .filter(|r| r.features[k].iter().all(|v| v.is_finite()))
        .collect();
    let x: Vec<Vec<f64>> = used.iter().map(|r| r.features[k].clone()).collect();
    let labels: Vec<bool> = used.iter().map(|r| r.label).collect();
    let groups: Vec<u64> = used.iter().map(|r| r.group).collect();
    let photo_groups: BTreeSet<u64> = used.iter().filter(|r| !r.label).map(|r| r.group).collect();
    let clf = classifier_of(kind, opts);
    let mut out = ClassifierComparison {
        feature_set: set,
        classifier: kind,
        features: set.columns().len(),
        photos: labels.iter().filter(|l| !**l).count(),
        samples: labels.iter().filter(|l| **l).count(),
        photo_groups: photo_groups.len(),
        mixed_groups: 0,
        auc: None,
        repeat_aucs: Vec::new(),
        p_value: None,
        folds: None,
        floor: None,
        excess: None,
        notes: Vec::new(),
    };
    let left_out = rows.len() - used.len();
    if left_out > 0 {
        out.notes.push(format!(
            "{left_out} image(s) left out: a {} value could not be measured",
            set.name()
        ));
    }
    // A permutation moves labels only between pure groups (of photos only, of samples only),
    // and only when there are both.
    let mut pure: BTreeMap<u64, Option<bool>> = BTreeMap::new();
    for (&g, &l) in groups.iter().zip(&labels) {
        pure.entry(g)
            .and_modify(|e| {
                if *e != Some(l) {
                    *e = None;
                }
            })
            .or_insert(Some(l));
    }
    let pure_of = |l: bool| pure.values().filter(|v| **v == Some(l)).count();
    let permutable = pure_of(true) > 0 && pure_of(false) > 0;
    if opts.permutations > 0 && !permutable {
        out.notes.push(format!(
            "no p-value: {} group(s) hold only photos and {} only samples; a permutation \
             moves labels between such groups only",
            pure_of(false),
            pure_of(true)
        ));
    }
    let test_opts = ClassifierTestOptions {
        k: opts.folds,
        repeats: opts.repeats,
        permutations: if permutable { opts.permutations } else { 0 },
        seed: opts.seed,
        pooling: opts.auc_pooling,
    };
    match classifier_test_with(&x, &labels, &groups, &clf, &test_opts) {
        Ok(t) => {
            out.auc = Some(t.auc);
            out.repeat_aucs = t.repeat_aucs.clone();
            out.folds = Some(t.folds);
            out.mixed_groups = t.mixed_groups;
            if t.mixed_groups > 0 {
                out.notes.push(format!(
                    "{} group(s) hold photos and samples: kept in one fold, never permuted",
                    t.mixed_groups
                ));
            }
            if test_opts.permutations > 0 {
                out.p_value = Some(t.p_value);
            }
        }
        Err(e) => out.notes.push(format!("no classifier test: {e}")),
    }
    match floor(&x, &labels, &groups, &photo_groups, &clf, opts) {
        Ok(f) => {
            out.excess = out.auc.map(|a| a - f.mean);
            out.floor = Some(f);
        }
        Err(e) => out.notes.push(format!("no real-vs-real floor: {e}")),
    }
    out
}

/// The real-vs-real floor: the photos' rows split by group into halves (see the module docs).
fn floor(
    x: &[Vec<f64>],
    labels: &[bool],
    groups: &[u64],
    photo_groups: &BTreeSet<u64>,
    clf: &Classifier,
    opts: &DatasetOptions,
) -> Result<Floor, String> {
    let g = photo_groups.len();
    if g < 4 {
        return Err(format!(
            "the photos have {g} group(s); two halves of at least 2 groups are needed"
        ));
    }
    let idx: Vec<usize> = (0..x.len()).filter(|&i| !labels[i]).collect();
    let xp: Vec<Vec<f64>> = idx.iter().map(|&i| x[i].clone()).collect();
    let gp: Vec<u64> = idx.iter().map(|&i| groups[i]).collect();
    let all: Vec<u64> = photo_groups.iter().copied().collect();
    let half = g / 2;
    let mut aucs = Vec::with_capacity(opts.floor_splits);
    for j in 0..opts.floor_splits {
        let mut order = all.clone();
        let mut rng = rng_for(opts.seed, FLOOR_STREAM, j as u64);
        for a in (1..order.len()).rev() {
            let b = rng.random_range(0..=a);
            order.swap(a, b);
        }
        let a_side: BTreeSet<u64> = order[..half].iter().copied().collect();
        let la: Vec<bool> = gp.iter().map(|g| a_side.contains(g)).collect();
        let t = classifier_test_with(
            &xp,
            &la,
            &gp,
            clf,
            &ClassifierTestOptions {
                k: opts.folds,
                repeats: opts.repeats,
                permutations: 0,
                seed: sub_seed(opts.seed, FLOOR_STREAM, j as u64),
                pooling: opts.auc_pooling,
            },
        )
        .map_err(|e| e.to_string())?;
        aucs.push(t.auc);
    }
    let n = aucs.len() as f64;
    let mean = aucs.iter().sum::<f64>() / n;
    let sd = if aucs.len() > 1 {
        (aucs.iter().map(|a| (a - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    Ok(Floor {
        mean,
        sd,
        min: aucs.iter().copied().fold(f64::INFINITY, f64::min),
        max: aucs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        aucs,
        halves: [half, g - half],
    })
}
