//! The feature sets a classifier sees (see the [module docs](super)).

use ndarray::Array2;
use serde::{Deserialize, Serialize};

use super::scene::{Measurement, SceneStats};

/// The side of the block grid of [`FeatureSet::Blocks`].
pub const BLOCKS: usize = 16;
/// The bins of [`FeatureSet::Histogram`] over `[0, 1]`.
pub const HISTOGRAM_BINS: usize = 32;
/// The ring width (px) of [`FeatureSet::Radial`].
pub const RING_PX: f64 = 2.0;
/// The outer radius (px) of [`FeatureSet::Radial`].
pub const RADIAL_PX: f64 = 64.0;

/// A feature set of the classifier tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FeatureSet {
    /// The image averaged over a 16 × 16 grid of blocks (256 values, row-major).
    Blocks,
    /// The 32-bin intensity histogram over `[0, 1]` (fractions of the pixels).
    Histogram,
    /// The background noise: σ, lag-1 correlation horizontally, vertically and diagonally,
    /// lag-2 correlation, the excess kurtosis of the lag-1 second differences over the flat
    /// background, and the noise level function's `a` and `b` (`σ² = a·I + b`, whole image).
    Noise,
    /// The mean intensity in 2-px rings about the main drop's centroid out to 64 px, over the
    /// background level (32 values; a ring beyond a small image repeats the last ring with
    /// pixels).
    Radial,
    /// The [`SceneStats`] as a vector (in the order of [`SceneStats::NAMES`]).
    Scene,
}

impl FeatureSet {
    /// Every feature set, in report order.
    pub const ALL: [FeatureSet; 5] = [
        FeatureSet::Blocks,
        FeatureSet::Histogram,
        FeatureSet::Noise,
        FeatureSet::Radial,
        FeatureSet::Scene,
    ];

    /// The set's name (as in JSON and on the command line).
    pub fn name(self) -> &'static str {
        match self {
            FeatureSet::Blocks => "blocks",
            FeatureSet::Histogram => "histogram",
            FeatureSet::Noise => "noise",
            FeatureSet::Radial => "radial",
            FeatureSet::Scene => "scene",
        }
    }

    /// The set named `name`.
    pub fn from_name(name: &str) -> Option<FeatureSet> {
        Self::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The names of the set's columns.
    pub fn columns(self) -> Vec<String> {
        match self {
            FeatureSet::Blocks => (0..BLOCKS * BLOCKS)
                .map(|i| format!("block[{},{}]", i / BLOCKS, i % BLOCKS))
                .collect(),
            FeatureSet::Histogram => (0..HISTOGRAM_BINS).map(|k| format!("hist[{k}]")).collect(),
            FeatureSet::Noise => [
                "sigma",
                "rho_horizontal",
                "rho_vertical",
                "rho_diagonal",
                "rho_lag2",
                "kurtosis",
                "nlf_a",
                "nlf_b",
            ]
            .iter()
            .map(|s| (*s).to_string())
            .collect(),
            FeatureSet::Radial => (0..rings())
                .map(|k| {
                    format!(
                        "ring[{}-{}px]",
                        k as f64 * RING_PX,
                        (k + 1) as f64 * RING_PX
                    )
                })
                .collect(),
            FeatureSet::Scene => SceneStats::NAMES.iter().map(|s| (*s).to_string()).collect(),
        }
    }
}

fn rings() -> usize {
    (RADIAL_PX / RING_PX).round() as usize
}

/// The block means of `img` on a `BLOCKS × BLOCKS` grid (block `i` spans rows
/// `⌊i·h/16⌋ .. ⌊(i+1)·h/16⌋`, likewise columns; an image narrower than 16 px repeats pixels).
fn blocks(img: &Array2<f32>) -> Vec<f64> {
    let (h, w) = img.dim();
    let span = |i: usize, n: usize| {
        let a = i * n / BLOCKS;
        let b = ((i + 1) * n / BLOCKS).max(a + 1).min(n);
        (a.min(n - 1), b)
    };
    let mut out = Vec::with_capacity(BLOCKS * BLOCKS);
    for i in 0..BLOCKS {
        let (r0, r1) = span(i, h);
        for j in 0..BLOCKS {
            let (c0, c1) = span(j, w);
            let mut s = 0.0;
            for r in r0..r1 {
                for c in c0..c1 {
                    s += f64::from(img[[r, c]]);
                }
            }
            out.push(s / ((r1 - r0) * (c1 - c0)) as f64);
        }
    }
    out
}

fn histogram(img: &Array2<f32>) -> Vec<f64> {
    let mut h = vec![0.0; HISTOGRAM_BINS];
    for &v in img.iter() {
        let k = ((v.clamp(0.0, 1.0) * HISTOGRAM_BINS as f32) as usize).min(HISTOGRAM_BINS - 1);
        h[k] += 1.0;
    }
    let n = img.len() as f64;
    h.iter_mut().for_each(|v| *v /= n);
    h
}

fn radial(img: &Array2<f32>, centroid: Option<(f64, f64)>, background: Option<f64>) -> Vec<f64> {
    let n = rings();
    let (Some((cy, cx)), Some(bg)) = (centroid, background.filter(|b| *b > 0.0)) else {
        return vec![f64::NAN; n];
    };
    let (mut sum, mut cnt) = (vec![0.0; n], vec![0usize; n]);
    for ((r, c), &v) in img.indexed_iter() {
        let d = ((r as f64 - cy).powi(2) + (c as f64 - cx).powi(2)).sqrt();
        let k = (d / RING_PX) as usize;
        if k < n {
            sum[k] += f64::from(v);
            cnt[k] += 1;
        }
    }
    // A ring beyond the image (a small crop) repeats the last ring with pixels.
    let mut last = f64::NAN;
    sum.iter()
        .zip(&cnt)
        .map(|(s, &c)| {
            if c > 0 {
                last = s / c as f64 / bg;
            }
            last
        })
        .collect()
}

fn noise(m: &Measurement) -> Vec<f64> {
    let nan = f64::NAN;
    let t = m.texture.as_ref();
    vec![
        m.stats.noise_sigma.unwrap_or(nan),
        t.map_or(nan, |t| t.horizontal),
        t.map_or(nan, |t| t.vertical),
        t.map_or(nan, |t| t.diagonal),
        t.map_or(nan, |t| t.lag2),
        m.kurtosis.unwrap_or(nan),
        m.nlf.as_ref().map_or(nan, |n| n.a),
        m.nlf.as_ref().map_or(nan, |n| n.b),
    ]
}

/// The feature vector of one image in one set (NaN where a value could not be measured).
pub(crate) fn features(set: FeatureSet, img: &Array2<f32>, m: &Measurement) -> Vec<f64> {
    match set {
        FeatureSet::Blocks => blocks(img),
        FeatureSet::Histogram => histogram(img),
        FeatureSet::Noise => noise(m),
        FeatureSet::Radial => radial(img, m.centroid, m.stats.background),
        FeatureSet::Scene => m
            .stats
            .values()
            .iter()
            .map(|v| v.unwrap_or(f64::NAN))
            .collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_and_histogram_of_a_ramp() {
        let img = Array2::from_shape_fn((32, 48), |(_, c)| c as f32 / 47.0);
        let b = blocks(&img);
        assert_eq!(b.len(), 256);
        // Block column 0 spans columns 0..3: mean 1/47.
        assert!((b[0] - 1.0 / 47.0).abs() < 1e-9);
        let h = histogram(&img);
        assert_eq!(h.len(), HISTOGRAM_BINS);
        assert!((h.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!(h[HISTOGRAM_BINS - 1] > 0.0);
        // A 4×4 image still gives 256 blocks.
        assert_eq!(blocks(&Array2::from_elem((4, 4), 0.5)).len(), 256);
        for s in FeatureSet::ALL {
            assert_eq!(FeatureSet::from_name(s.name()), Some(s));
        }
    }

    #[test]
    fn rings_relative_to_the_background() {
        let img = Array2::from_elem((40, 40), 0.5f32);
        let r = radial(&img, Some((20.0, 20.0)), Some(0.5));
        assert_eq!(r.len(), 32);
        assert!((r[0] - 1.0).abs() < 1e-12);
        // Beyond the corner (28 px) no pixel: the last ring with pixels.
        assert_eq!(r[31], r[14]);
        assert!(radial(&img, None, Some(0.5)).iter().all(|v| v.is_nan()));
    }
}
