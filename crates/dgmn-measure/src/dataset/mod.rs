//! Dataset realism: can a set of synthetic images be told apart from a camera's photographs?
//!
//! [`compare_datasets`] compares a set of **photos** (crops, or whole camera frames that it cuts
//! into crops) with a set of **samples** (the `degraded/` images of a `dgmn synth` dataset, or
//! any images of one size) in two ways: per scene statistic (the two distributions, a
//! Kolmogorov–Smirnov test, whether the samples' median lies in the photos' 5–95 % range), and
//! by classifiers (logistic regression and a random forest on five feature sets, grouped
//! cross-validation, a permutation p-value and the real-vs-real floor). No fitting metric is
//! involved anywhere: what a fit optimises cannot be its own judge.
//!
//! # Scene statistics ([`SceneStats`], [`scene_stats`])
//!
//! The drops are segmented by [`dgmn_droplet::ideal_from_real`] (Otsu threshold after σ = 1 px
//! smoothing, holes filled, specks below 30 px dropped; the paper's options, whose mask,
//! threshold and components are those of the defaults). The **main drop** is the largest
//! 8-connected component. The **backlight** `B` is a degree-2 polynomial least-squares fit to
//! the background (refitted once without residuals beyond 3 robust σ): first to the pixels
//! farther than 10 px from the drops, then, when the edge is wider than 10/3 px, to the final
//! background region below. With the **edge width** `W`:
//!
//! * **background**: the median of the pixels farther than `max(10, 3 W)` px (Euclidean) from
//!   the drop mask (every component), the *background region*; at least [`MIN_BACKGROUND_PX`]
//!   such pixels are needed;
//! * **droplet**: the median of the main drop's dark core, the pixels more than 3 px inside the
//!   main drop's (hole-filled) outline without the bright spot (first the median of the core
//!   pixels at or below the segmentation threshold, `d₁`; then the median of the core pixels
//!   that are not brighter than halfway between `d₁` and `B`);
//! * **spot_fraction**: the pixels of the main drop's filled mask whose σ = 1 px smoothed value is
//!   brighter than halfway between the droplet level and the local backlight `B(x)`, in
//!   8-connected components that do not reach the outline (the outline's own pixels sit at the
//!   segmentation threshold), over the drop's area; 0 when there are none;
//! * **unevenness**: the background region smoothed by a Gaussian of σ = 8 px by normalised
//!   convolution (`G∗(I·m) / G∗m`, so the drop does not leak in), then `(p95 − p5) / median`
//!   over the region;
//! * **noise_sigma**: [`crate::estimate_noise`] over the background region (lag-6 second
//!   differences, the per-pixel σ even for JPEG-correlated noise);
//! * **noise_lag1**, **noise_lag2**: [`crate::estimate_correlation`] over the background region
//!   (mean of the horizontal and vertical correlation at 1 px, and at 2 px);
//! * **edge_width**: the 10–90 % width of the median edge profile across the outline
//!   ([`crate::edge_frame`] + [`crate::edge_stats`], on the segmentation's outline with the
//!   backlight `B` and the droplet's transmission `τ`, the 5 % quantile of the dark core over
//!   `B`, as [`dgmn_droplet::ideal_from_real`] takes it);
//! * **drop_size**: the equivalent diameter `2√(A/π)` of the main drop;
//! * **aspect**: `√(λ₁/λ₂)` of the main drop's second moments (1 = round);
//! * **objects**: the number of components of the mask.
//!
//! A statistic that cannot be measured is `None`, with the reason in
//! [`SceneStats::unmeasured`]; an image in which no drop can be segmented has none at all and is
//! left out of the comparison (listed in [`DatasetComparison::skipped`]).
//!
//! # Feature sets ([`FeatureSet`])
//!
//! `blocks` (the image averaged to 16 × 16 blocks: layout, drop size and position, backlight),
//! `histogram` (32 bins over `[0, 1]`: levels and contrast), `noise` (background σ, lag-1
//! horizontal / vertical / diagonal correlation, lag-2 correlation, the excess kurtosis of the
//! lag-1 second differences over the flat background, and the noise level function's `a`, `b`
//! over the whole image), `radial` (mean intensity in 2-px rings about the main drop's centroid
//! out to 64 px, over the background level: edge, rim and halo; rings beyond a small image
//! repeat the last ring with pixels) and `scene` (the scene statistics
//! as a vector). An image is left out of a feature set's tests when one of the set's values
//! could not be measured (the counts used are reported per test).
//!
//! # Photos: crops and whole frames
//!
//! The crop size `S` is the samples' image size (all samples must have one size), or
//! [`DatasetOptions::crop_size`] (which must then equal it). A photo of size `S` is used as it
//! is, one crop, in its group (the caller's, e.g. from a groups file ([`parse_groups`]; the
//! InkJetDroplet `MANIFEST.tsv`'s `source_frame` column), else its own name). A larger photo is a
//! whole frame: [`dgmn_droplet::analyze_frame`] finds its main drop, and `crops_per_frame`
//! windows of `S` are placed by [`dgmn_droplet::frame::window_centred`] (centred on the drop's
//! bounding box moved by a shift uniform in `±S/8` per axis, inside the frame, the nozzle
//! wherever it falls, as `dgmn synth --camera` places its drops; with
//! [`CropPlacement::ClearOfNozzle`], moved off the nozzle where it can be, as fits are) — all
//! in the frame's group. A frame without a main drop is skipped and named
//! in the result.
//!
//! # Classifier tests
//!
//! Labels: `true` for a sample, `false` for a photo. Groups: a photo carries its group (a
//! frame's crops share one), every sample is its own group (unless the caller gives samples
//! groups). Each feature set × classifier is tested by
//! [`crate::twosample::classifier_test_with`]: grouped, stratified folds (one group never in
//! training and test at once), the AUC over the pairs of a photo and a sample that share a test
//! fold (both scored by one model; [`DatasetOptions::auc_pooling`]) averaged over repeats, and
//! a p-value from permutations of whole groups' labels. The **real-vs-real floor** is the
//! same cross-validation on the photos alone, split into two halves **by group** (`⌊G/2⌋` of
//! the `G` photo groups against the rest, `floor_splits` seeded splits, no permutations), on the
//! same features in the same run: the AUC that differences between frames alone produce. It is
//! reported as mean, standard deviation, minimum and maximum, and `auc − floor` is the excess
//! of the samples over that floor. Balance: by default as many samples as usable photo crops are
//! taken, in a seeded order, from the dataset ([`DatasetOptions::samples`] sets another number).
//!
//! Caveats: the KS p-values treat the crops of one frame as independent (they are not: the
//! grouped classifier tests are the ones to trust for significance); with few photo groups the
//! floor's spread is large and a permutation p-value cannot fall below
//! `1 / (1 + permutations)`. With few groups, out-of-fold scores *pooled* over folds
//! ([`AucPooling::Pooled`], the estimator before) pull AUCs below 0.5 even where nothing
//! differs, because each fold's model leans away from the class of the groups it left out: on
//! the 8 InkJetDroplet frames the pooled floor's mean was 0.26–0.51. On null data of two halves
//! of 2 + 2 groups this module gave a mean of 0.23 pooled and 0.51 within folds (1000 sets), and
//! sklearn 0.19 and 0.44 (100 sets; [`AucPooling`] gives more figures). The default compares
//! only scores of one model; read `auc − floor` with the floor's spread all the same.
//!
//! # Cost
//!
//! A test costs `(1 + permutations) · repeats · folds` classifier fits and its floor `floor_splits
//! · repeats · folds`; a test with no group of photos only or of samples only has no permutation
//! that could move a label and runs none. Defaults: 5 folds, 3 repeats, 100 permutations (p-values
//! down to 1/101), forests of 100 trees, 5 floor splits. Measured with `dgmn compare --dataset`
//! on the 8 InkJetDroplet frames (48 crops of 230 × 230) against 48 `dgmn synth` samples, all
//! five feature sets and both classifiers, on a 2-core AMD EPYC (KVM guest) shared with another
//! job (load 3–4): 54 s of CPU (56 s wall, 240 MB); without permutations 17 s of CPU (reading and
//! cutting the frames and measuring the 96 crops ≈ 13 s of it). The work is parallel (images,
//! permutations, repeats, folds), so two free cores take about half the CPU time, ≈ 30 s; the
//! permutations are ~70 % of it (`permutations` scales them), the 256 block features the
//! costliest set.
//!
//! # Seeds
//!
//! Every draw follows from [`DatasetOptions::seed`] by [`crate::twosample::sub_seed`]: the crop
//! shifts of frame `name` from [`CROP_STREAM`] and the FNV-1a hash of the name, the order in
//! which samples are taken from [`SAMPLE_STREAM`], the floor's split `j` from [`FLOOR_STREAM`]
//! and `j`, the folds, forests and permutations as [`crate::twosample`] documents. Images are
//! measured in parallel and collected in order: the thread count never changes a number.

mod crops;
mod features;
mod report;
mod run;
mod scene;

use ndarray::Array2;
use serde::{Deserialize, Serialize};

pub use crops::{
    CROP_STREAM, CropInfo, PhotoCrop, PreparedPhotos, SAMPLE_STREAM, crop, fnv1a, group_of,
    parse_groups, prepare_photos,
};
pub use features::{BLOCKS, FeatureSet, HISTOGRAM_BINS, RADIAL_PX, RING_PX};
pub use scene::{
    BackgroundNoise, CORE_EROSION_PX, MIN_BACKGROUND_PX, SceneStats, UNEVENNESS_SIGMA, Unmeasured,
    background_noise, scene_stats,
};

pub use run::{FLOOR_STREAM, compare_datasets, compare_datasets_with, group_key};

/// How a test's out-of-fold scores become its AUC ([`DatasetOptions::auc_pooling`]).
pub use crate::twosample::AucPooling;

use crate::Result;
use scene::quantile_sorted;

/// Errors of the dataset comparison; each names the image, the file line or the option.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DatasetError {
    /// A set without images.
    #[error("no {side}: the set is empty")]
    Empty {
        /// `"photos"` or `"samples"`.
        side: &'static str,
    },
    /// An image of another size than the set's first.
    #[error(
        "{side}: {name} is {}×{} (width×height), but {first} is {}×{}: the {side} must all have one size",
        size.1, size.0, expected.1, expected.0
    )]
    MixedSizes {
        /// `"samples"` (photos may be frames of any size at least the crop's).
        side: &'static str,
        /// The odd image.
        name: String,
        /// Its size `(rows, cols)`.
        size: (usize, usize),
        /// The first image.
        first: String,
        /// Its size `(rows, cols)`.
        expected: (usize, usize),
    },
    /// A photo smaller than the crop size.
    #[error(
        "photo {name} is {}×{} (width×height), smaller than the crop size {}×{}: a photo must be a \
         crop of that size or a frame larger than it",
        size.1, size.0, crop.1, crop.0
    )]
    PhotoTooSmall {
        /// The photo.
        name: String,
        /// Its size `(rows, cols)`.
        size: (usize, usize),
        /// The crop size `(rows, cols)`.
        crop: (usize, usize),
    },
    /// No image of a set could be measured.
    #[error("nothing to compare: no {side} image holds a drop that can be measured ({detail})")]
    NothingMeasurable {
        /// `"photos"` or `"samples"`.
        side: &'static str,
        /// The first images and why.
        detail: String,
    },
    /// A bad line of a groups file.
    #[error("groups file, line {line}: {reason}")]
    Groups {
        /// The line (from 1; 0 for the file as a whole).
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// An image that cannot be measured at all (empty, or a non-finite value).
    #[error("{name}: {reason}")]
    BadImage {
        /// The image.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// An invalid option.
    #[error("invalid dataset option `{name}`: {reason}")]
    InvalidOption {
        /// Its name.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// One image of a set: its name (a file name; used in messages), the image and optionally its
/// group.
#[derive(Debug, Clone)]
pub struct LabelledImage {
    /// The name.
    pub name: String,
    /// The image, values in `[0, 1]`.
    pub image: Array2<f32>,
    /// Its group (dependent images share one; groups are compared by their last path
    /// component, [`group_key`]). `None`: a photo is its own group (a frame's crops share the
    /// frame's), a sample is its own group. A sample given a photo's group shares it (a crop of
    /// the same frame).
    pub group: Option<String>,
}

impl LabelledImage {
    /// An image without a group.
    pub fn new(name: impl Into<String>, image: Array2<f32>) -> Self {
        Self {
            name: name.into(),
            image,
            group: None,
        }
    }
}

/// A set of images read on demand: a folder on disk (the caller reads the files) or images in
/// memory (`[LabelledImage]`). [`compare_datasets_with`] asks every image's size first, then
/// loads the photos and only the samples it measures, in parallel (hence `Sync`).
pub trait ImageSource: Sync {
    /// The number of images.
    fn len(&self) -> usize;
    /// Whether there are none.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Image `i`'s name (used in the result and in messages).
    fn name(&self, i: usize) -> String;
    /// Image `i`'s group, if known (see [`LabelledImage::group`]).
    fn group(&self, i: usize) -> Option<String>;
    /// Image `i`'s size `(rows, cols)`, from its header where it can; `Err` (in words) when it
    /// cannot be read.
    fn size(&self, i: usize) -> Result<(usize, usize), String>;
    /// Image `i`; `Err` (in words) when it cannot be read.
    fn load(&self, i: usize) -> Result<Array2<f32>, String>;
}

impl ImageSource for [LabelledImage] {
    fn len(&self) -> usize {
        <[LabelledImage]>::len(self)
    }
    fn name(&self, i: usize) -> String {
        self[i].name.clone()
    }
    fn group(&self, i: usize) -> Option<String> {
        self[i].group.clone()
    }
    fn size(&self, i: usize) -> Result<(usize, usize), String> {
        Ok(self[i].image.dim())
    }
    fn load(&self, i: usize) -> Result<Array2<f32>, String> {
        Ok(self[i].image.clone())
    }
}

/// The classifiers of the tests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassifierKind {
    /// L2-regularised logistic regression on standardised features.
    Logistic,
    /// A random forest.
    Forest,
}

impl ClassifierKind {
    /// The name (as in JSON).
    pub fn name(self) -> &'static str {
        match self {
            ClassifierKind::Logistic => "logistic",
            ClassifierKind::Forest => "forest",
        }
    }
}

/// Where a whole frame's crops are placed about its main drop ([`prepare_photos`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CropPlacement {
    /// Centred on the drop's box moved by the seeded shift, clamped inside the frame, the
    /// nozzle wherever it falls ([`dgmn_droplet::frame::window_centred`]): as
    /// `dgmn synth --camera` places its drops, which draws the nozzle at its measured distance
    /// (the default).
    #[default]
    Centred,
    /// Then moved off the frame's edge objects where it can be
    /// ([`dgmn_droplet::frame::window_around`], the rule of the fits' windows): for samples that
    /// draw no nozzle.
    ClearOfNozzle,
}

impl CropPlacement {
    /// The name (as in JSON and on the command line).
    pub fn name(self) -> &'static str {
        match self {
            CropPlacement::Centred => "centred",
            CropPlacement::ClearOfNozzle => "clear_of_nozzle",
        }
    }
}

/// Options of [`compare_datasets`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DatasetOptions {
    /// The crop side `S` (px); `None` (default): the samples' size. Must equal the samples' size.
    pub crop_size: Option<usize>,
    /// Crops cut from each whole frame (default 6).
    pub crops_per_frame: usize,
    /// Where a frame's crops are placed (default [`CropPlacement::Centred`]).
    pub crop_placement: CropPlacement,
    /// Samples to take from the dataset; `None` (default): as many as usable photo crops.
    pub samples: Option<usize>,
    /// The seed of every draw (default 0).
    pub seed: u64,
    /// Folds of the grouped cross-validation (default 5; with
    /// [`AucPooling::WithinFold`] at most the groups of the class with fewer).
    pub folds: usize,
    /// How the out-of-fold scores become an AUC (default [`AucPooling::WithinFold`]: pairs
    /// within a test fold only; [`AucPooling::Pooled`], the estimator before, falls below 0.5
    /// with few groups).
    pub auc_pooling: AucPooling,
    /// Cross-validation repeats (default 3).
    pub repeats: usize,
    /// Group-label permutations of the p-value (default 100; 0: no p-value).
    pub permutations: usize,
    /// Trees of the random forest (default 100).
    pub trees: usize,
    /// Seeded group splits of the real-vs-real floor (default 5).
    pub floor_splits: usize,
    /// The logistic regression's `C` (default 1).
    pub logistic_c: f64,
    /// The feature sets to test (default all five).
    pub feature_sets: Vec<FeatureSet>,
    /// The classifiers (default logistic regression and the forest).
    pub classifiers: Vec<ClassifierKind>,
    /// Also return every feature vector ([`DatasetComparison::features`]; default false).
    pub return_features: bool,
}

impl Default for DatasetOptions {
    fn default() -> Self {
        Self {
            crop_size: None,
            crops_per_frame: 6,
            crop_placement: CropPlacement::Centred,
            samples: None,
            seed: 0,
            folds: 5,
            auc_pooling: AucPooling::WithinFold,
            repeats: 3,
            permutations: 100,
            trees: 100,
            floor_splits: 5,
            logistic_c: 1.0,
            feature_sets: FeatureSet::ALL.to_vec(),
            classifiers: vec![ClassifierKind::Logistic, ClassifierKind::Forest],
            return_features: false,
        }
    }
}

impl DatasetOptions {
    /// Check the options.
    ///
    /// # Errors
    /// [`DatasetError::InvalidOption`] naming the option.
    pub fn validate(&self) -> Result<(), DatasetError> {
        let bad =
            |name: &'static str, reason: String| Err(DatasetError::InvalidOption { name, reason });
        if self.crop_size == Some(0) {
            return bad("crop_size", "0 px".into());
        }
        if self.crops_per_frame == 0 || self.crops_per_frame > 1000 {
            return bad(
                "crops_per_frame",
                format!("{} (1 to 1000)", self.crops_per_frame),
            );
        }
        if self.samples == Some(0) {
            return bad("samples", "0 (at least 1)".into());
        }
        if self.folds < 2 {
            return bad("folds", format!("{} (at least 2)", self.folds));
        }
        if self.repeats == 0 {
            return bad("repeats", "0 (at least 1)".into());
        }
        if self.trees == 0 {
            return bad("trees", "0 (at least 1)".into());
        }
        if self.floor_splits == 0 {
            return bad("floor_splits", "0 (at least 1)".into());
        }
        if !(self.logistic_c.is_finite() && self.logistic_c > 0.0) {
            return bad("logistic_c", format!("{} (must be > 0)", self.logistic_c));
        }
        if self.feature_sets.is_empty() {
            return bad("feature_sets", "none chosen".into());
        }
        if self.classifiers.is_empty() {
            return bad("classifiers", "none chosen".into());
        }
        Ok(())
    }
}

/// An image left out, and why.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    /// `"photos"` or `"samples"`.
    pub side: String,
    /// The image (or frame).
    pub name: String,
    /// Why.
    pub reason: String,
}

/// A statistic that could not be measured on one image of the comparison.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct UnmeasuredIn {
    /// `"photos"` or `"samples"`.
    pub side: String,
    /// The image.
    pub name: String,
    /// The statistic and why.
    #[serde(flatten)]
    pub what: Unmeasured,
}

/// The distribution of one statistic over one set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Images on which it was measured.
    pub n: usize,
    /// 5th percentile (linear interpolation).
    pub p5: Option<f64>,
    /// Median.
    pub median: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
}

impl Summary {
    fn of(values: &[f64]) -> Self {
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        Summary {
            n: v.len(),
            p5: quantile_sorted(&v, 0.05),
            median: quantile_sorted(&v, 0.5),
            p95: quantile_sorted(&v, 0.95),
        }
    }
}

/// One scene statistic, photos against samples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatisticComparison {
    /// The statistic (one of [`SceneStats::NAMES`]).
    pub statistic: String,
    /// Over the photo crops.
    pub photos: Summary,
    /// Over the samples.
    pub samples: Summary,
    /// The two-sample KS statistic `D` (`None` when a side has no value).
    pub ks_statistic: Option<f64>,
    /// Its p-value (SciPy's `ks_2samp`; crops of a frame counted as independent).
    pub ks_p_value: Option<f64>,
    /// Whether the samples' median lies in the photos' 5–95 % range.
    pub median_in_range: Option<bool>,
    /// Usable photos on which it could not be measured.
    pub unmeasured_photos: usize,
    /// Usable samples on which it could not be measured.
    pub unmeasured_samples: usize,
}

/// The real-vs-real floor of a test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Floor {
    /// Mean AUC over the splits.
    pub mean: f64,
    /// Standard deviation over the splits (0 for one split).
    pub sd: f64,
    /// Lowest split AUC.
    pub min: f64,
    /// Highest split AUC.
    pub max: f64,
    /// Each split's AUC.
    pub aucs: Vec<f64>,
    /// Groups in the two halves.
    pub halves: [usize; 2],
}

/// One feature set × classifier test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassifierComparison {
    /// The feature set.
    pub feature_set: FeatureSet,
    /// The classifier.
    pub classifier: ClassifierKind,
    /// Features per image.
    pub features: usize,
    /// Photo crops used (their values all measured).
    pub photos: usize,
    /// Samples used.
    pub samples: usize,
    /// Photo groups among them.
    pub photo_groups: usize,
    /// Groups holding photos and samples (a sample named in the groups file with a photo's
    /// group): kept together in one fold and never permuted.
    pub mixed_groups: usize,
    /// Mean out-of-fold AUC, samples against photos (0.5: indistinguishable).
    pub auc: Option<f64>,
    /// The AUC of each repeat.
    pub repeat_aucs: Vec<f64>,
    /// The permutation p-value (`None` without permutations).
    pub p_value: Option<f64>,
    /// Folds actually used.
    pub folds: Option<usize>,
    /// The real-vs-real floor (`None` with fewer than 4 photo groups).
    pub floor: Option<Floor>,
    /// `auc − floor.mean`.
    pub excess: Option<f64>,
    /// Why something is missing.
    pub notes: Vec<String>,
}

/// Feature vectors of one set, for cross-checks ([`DatasetOptions::return_features`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureTable {
    /// The feature set.
    pub feature_set: FeatureSet,
    /// Column names.
    pub columns: Vec<String>,
    /// One row per usable image (photos first), NaN (JSON `null`) where unmeasured.
    pub rows: Vec<Vec<f64>>,
    /// `true` for a sample.
    pub labels: Vec<bool>,
    /// Group ids (as the tests use them).
    pub groups: Vec<u64>,
    /// Image names.
    pub names: Vec<String>,
}

/// The counts of one side.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct SideCounts {
    /// Images given.
    pub inputs: usize,
    /// Images measured (photos: crops; samples: taken from the dataset).
    pub measured: usize,
    /// Images with a drop (used).
    pub usable: usize,
    /// Groups among the usable images.
    pub groups: usize,
}

/// The result of [`compare_datasets`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DatasetComparison {
    /// The crop size `[rows, cols]`.
    pub crop_size: [usize; 2],
    /// Photo counts.
    pub photos: SideCounts,
    /// Sample counts.
    pub samples: SideCounts,
    /// Per scene statistic.
    pub statistics: Vec<StatisticComparison>,
    /// Per feature set × classifier.
    pub tests: Vec<ClassifierComparison>,
    /// Images left out (unreadable, no drop, a frame without a main drop), with reasons.
    pub skipped: Vec<Skipped>,
    /// The statistics that could not be measured on a used image: side, image, statistic and
    /// reason ([`Unmeasured`]).
    pub unmeasured: Vec<UnmeasuredIn>,
    /// The photo crops measured.
    pub photo_crops: Vec<CropInfo>,
    /// The samples measured, in the dataset's order.
    pub samples_used: Vec<String>,
    /// The options of the run.
    pub options: DatasetOptions,
    /// The feature vectors, when asked for.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub features: Option<Vec<FeatureTable>>,
}
