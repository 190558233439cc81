//! Two-sample testing: can two sets of samples be told apart?
//!
//! The module knows nothing of images: its inputs are feature vectors (rows of `f64`), boolean
//! labels (which of the two samples a row belongs to) and group ids (rows of one group are
//! dependent, for example crops of one photograph, and are never split between training and
//! testing). It provides
//!
//! * [`ks_2samp`]: the two-sample Kolmogorov–Smirnov test of one statistic, the same statistic
//!   and p-value as `scipy.stats.ks_2samp(a, b)` (its documentation says exactly what is
//!   matched);
//! * [`roc_auc`]: the area under the ROC curve in its Mann–Whitney form (ties count half), equal
//!   to `sklearn.metrics.roc_auc_score`;
//! * [`LogisticRegression`]: L2-regularised logistic regression with sklearn's objective (`C`,
//!   unpenalised intercept), solved by Newton's method with a line search, and the
//!   [`Standardizer`] (sklearn's `StandardScaler`) fitted on training rows only;
//! * [`RandomForest`]: CART trees with Gini impurity on bootstrap samples, sklearn's
//!   `RandomForestClassifier` defaults, deterministic from a seed whatever the thread count;
//! * [`grouped_folds`]: stratified k-fold cross-validation that never splits a group (sklearn's
//!   `StratifiedGroupKFold` heuristic, shuffled by a seed);
//! * [`classifier_test`]: the classifier two-sample test, out-of-fold scores → AUC per repeat
//!   (by default over the pairs within each test fold, [`AucPooling`]: pooling the folds' scores
//!   biases it below 0.5 with few groups), with a permutation p-value that permutes labels
//!   between whole groups.
//!
//! ## Seeds
//!
//! Every random draw comes from a [`rand_pcg::Pcg64Mcg`] seeded by [`sub_seed`]`(seed, stream,
//! index)`, a splitmix64 mix of the user's seed, a fixed stream constant (fold shuffles, tree
//! bootstraps, label permutations; see the constants of each function) and an index (repeat,
//! tree, permutation). Work run in parallel (trees, permutations) only evaluates pure functions
//! of their own seeds and is combined in a fixed order, so the number of rayon threads never
//! changes a result.

mod auc;
mod classifier;
mod cv;
mod forest;
mod ks;
mod logistic;

pub use auc::roc_auc;
pub use classifier::{
    AucPooling, Classifier, ClassifierTest, ClassifierTestOptions, DEFAULT_PERMUTATIONS,
    FIT_STREAM, FittedClassifier, PERMUTATION_STREAM, REPEAT_STREAM, classifier_test,
    classifier_test_with, out_of_fold_scores, within_fold_auc,
};
pub use cv::{FOLD_STREAM, Fold, grouped_folds};
pub use forest::{ForestModel, RandomForest, TREE_STREAM};
pub use ks::{KsMethod, KsResult, ks_2samp};
pub use logistic::{LogisticModel, LogisticRegression, Standardizer};

/// Errors of the two-sample tests; each names the offending input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TwoSampleError {
    /// A sample (or the whole data set) with no values.
    #[error("{what} is empty")]
    Empty {
        /// Which input (`"a"`, `"b"`, `"x"`, …).
        what: &'static str,
    },
    /// A NaN (or, where values must be finite, an infinity) in an input.
    #[error("{what}[{index}] is {value}, not a number the test can use")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// The flat index of the value (for feature rows: `row * columns + column`).
        index: usize,
        /// The value.
        value: f64,
    },
    /// A non-finite feature value, by row and column.
    #[error("feature x[{row}][{col}] is {value}; features must be finite")]
    NonFiniteFeature {
        /// The row (sample).
        row: usize,
        /// The column (feature).
        col: usize,
        /// The value.
        value: f64,
    },
    /// Two inputs that must have one entry per sample have different lengths.
    #[error("{what} has {got} entries, expected {expected} (one per sample)")]
    LengthMismatch {
        /// Which input.
        what: &'static str,
        /// Its length.
        got: usize,
        /// The length required.
        expected: usize,
    },
    /// A feature row of another length than the first row.
    #[error("row {row} of x has {got} features, row 0 has {expected}")]
    RaggedRows {
        /// The row.
        row: usize,
        /// Its length.
        got: usize,
        /// The first row's length.
        expected: usize,
    },
    /// Labels of only one class where both are needed.
    #[error("{what}: every label is {label}; both classes are needed")]
    OneClass {
        /// What needed both classes (the input, or a training fold).
        what: String,
        /// The only label present.
        label: bool,
    },
    /// Too few groups of a class for the cross-validation asked for.
    #[error("class {label} has {got} group(s); at least {needed} are needed")]
    TooFewGroups {
        /// The class.
        label: bool,
        /// Its number of groups.
        got: usize,
        /// The minimum.
        needed: usize,
    },
    /// An invalid parameter.
    #[error("invalid parameter `{name}`: {reason}")]
    InvalidParameter {
        /// Its name.
        name: &'static str,
        /// Why.
        reason: String,
    },
}

/// Result alias of the two-sample module.
pub type Result<T, E = TwoSampleError> = std::result::Result<T, E>;

/// The splitmix64 finaliser (Steele, Lea & Flood's generator applied once to `x`).
pub(crate) fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The seed of item `index` of the random stream `stream` under the user's `seed`:
/// `splitmix64(splitmix64(seed ^ splitmix64(stream)) ^ splitmix64(index + 1))`. Stable across
/// versions, platforms and thread counts.
pub fn sub_seed(seed: u64, stream: u64, index: u64) -> u64 {
    splitmix64(splitmix64(seed ^ splitmix64(stream)) ^ splitmix64(index.wrapping_add(1)))
}

/// A generator for item `index` of `stream` under `seed`.
pub(crate) fn rng_for(seed: u64, stream: u64, index: u64) -> rand_pcg::Pcg64Mcg {
    use rand::SeedableRng;
    rand_pcg::Pcg64Mcg::seed_from_u64(sub_seed(seed, stream, index))
}

/// Checks that `x` is a non-empty rectangular matrix of finite values with `n` rows (when
/// given); returns the number of columns.
pub(crate) fn check_features(x: &[Vec<f64>], n: Option<usize>) -> Result<usize> {
    if x.is_empty() {
        return Err(TwoSampleError::Empty { what: "x" });
    }
    if let Some(n) = n
        && x.len() != n
    {
        return Err(TwoSampleError::LengthMismatch {
            what: "x",
            got: x.len(),
            expected: n,
        });
    }
    let d = x[0].len();
    for (row, r) in x.iter().enumerate() {
        if r.len() != d {
            return Err(TwoSampleError::RaggedRows {
                row,
                got: r.len(),
                expected: d,
            });
        }
        if let Some((col, &value)) = r.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(TwoSampleError::NonFiniteFeature { row, col, value });
        }
    }
    Ok(d)
}

/// Checks that `labels` has `n` entries of both classes; returns (positives, negatives).
pub(crate) fn check_labels(labels: &[bool], n: usize, what: &str) -> Result<(usize, usize)> {
    if labels.len() != n {
        return Err(TwoSampleError::LengthMismatch {
            what: "labels",
            got: labels.len(),
            expected: n,
        });
    }
    let pos = labels.iter().filter(|&&l| l).count();
    if pos == 0 || pos == n {
        return Err(TwoSampleError::OneClass {
            what: what.to_string(),
            label: pos == n,
        });
    }
    Ok((pos, n - pos))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_reference_values() {
        // The splitmix64 sequence from state 0 (Vigna's reference): 0xe220a8397b1dcdaf, ...
        assert_eq!(splitmix64(0), 0xe220_a839_7b1d_cdaf);
        assert_ne!(sub_seed(1, 2, 3), sub_seed(1, 2, 4));
        assert_ne!(sub_seed(1, 2, 3), sub_seed(1, 3, 3));
    }

    #[test]
    fn feature_checks_name_the_bad_input() {
        assert_eq!(
            check_features(&[], None),
            Err(TwoSampleError::Empty { what: "x" })
        );
        assert_eq!(
            check_features(&[vec![1.0, 2.0], vec![1.0]], None),
            Err(TwoSampleError::RaggedRows {
                row: 1,
                got: 1,
                expected: 2
            })
        );
        let e = check_features(&[vec![1.0, 2.0], vec![1.0, f64::NAN]], None).unwrap_err();
        assert!(matches!(
            e,
            TwoSampleError::NonFiniteFeature { row: 1, col: 1, .. }
        ));
        assert!(matches!(
            check_labels(&[true, true], 2, "labels"),
            Err(TwoSampleError::OneClass { label: true, .. })
        ));
    }
}
