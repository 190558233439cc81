//! The classifier two-sample test: can a classifier tell the two samples apart out of fold?

use std::collections::{BTreeMap, BTreeSet};

use rand::Rng;
use rayon::prelude::*;

use super::cv::{Fold, grouped_folds};
use super::forest::{ForestModel, RandomForest};
use super::logistic::{LogisticModel, LogisticRegression, Standardizer};
use super::{Result, TwoSampleError, check_features, check_labels, rng_for, roc_auc, sub_seed};

/// The permutations of [`classifier_test`] (and the default of
/// [`ClassifierTestOptions::permutations`]).
pub const DEFAULT_PERMUTATIONS: usize = 200;

/// The stream of the fold shuffle of repeat `r`: folds from `sub_seed(seed, REPEAT_STREAM, r)`.
pub const REPEAT_STREAM: u64 = 0x7265_7065_6174; // "repeat"
/// The stream of permutation `p`'s shuffle of the group labels.
pub const PERMUTATION_STREAM: u64 = 0x7065_726d; // "perm"
/// The stream of the forests' seeds (see [`classifier_test_with`]).
pub const FIT_STREAM: u64 = 0x0066_6974; // "fit"

/// The classifier of a two-sample test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Classifier {
    /// Logistic regression on features standardised on the training rows.
    Logistic(LogisticRegression),
    /// A random forest on the raw features (its splits do not depend on feature scales).
    Forest(RandomForest),
}

/// A fitted [`Classifier`]: the pipeline that scores new rows.
#[derive(Debug, Clone, PartialEq)]
pub enum FittedClassifier {
    /// [`Standardizer`] fitted on the training rows, then the logistic model on the
    /// standardised rows (sklearn's `make_pipeline(StandardScaler(), LogisticRegression(C))`).
    Logistic {
        /// The standardisation of the training rows.
        scaler: Standardizer,
        /// The model on standardised features.
        model: LogisticModel,
    },
    /// The forest.
    Forest(ForestModel),
}

impl Classifier {
    /// Fits the classifier to rows `x` and labels `y`; a forest is grown from `seed` (its own
    /// `seed` field is replaced), logistic regression uses no randomness.
    pub fn fit(&self, x: &[Vec<f64>], y: &[bool], seed: u64) -> Result<FittedClassifier> {
        match self {
            Classifier::Logistic(lr) => {
                let scaler = Standardizer::fit(x)?;
                let xs = scaler.transform(x)?;
                let model = lr.fit(&xs, y)?;
                Ok(FittedClassifier::Logistic { scaler, model })
            }
            Classifier::Forest(rf) => Ok(FittedClassifier::Forest(
                RandomForest { seed, ..*rf }.fit(x, y)?,
            )),
        }
    }
}

impl FittedClassifier {
    /// The probability of the positive class for each row of `x`.
    pub fn predict_proba(&self, x: &[Vec<f64>]) -> Result<Vec<f64>> {
        match self {
            FittedClassifier::Logistic { scaler, model } => {
                model.predict_proba(&scaler.transform(x)?)
            }
            FittedClassifier::Forest(f) => f.predict_proba(x),
        }
    }
}

/// Scores every sample by a classifier fitted on the other folds: fold `f`'s model is fitted
/// on `x[fold.train]` (a forest from seed `sub_seed(seed, FIT_STREAM, f)`) and scores
/// `x[fold.test]`. The folds must test every sample once (as [`grouped_folds`]' do).
///
/// Errors: a training fold of one class (named by its index), or the errors of the fit.
pub fn out_of_fold_scores(
    x: &[Vec<f64>],
    labels: &[bool],
    folds: &[Fold],
    classifier: &Classifier,
    seed: u64,
) -> Result<Vec<f64>> {
    let n = x.len();
    check_features(x, None)?;
    if labels.len() != n {
        return Err(TwoSampleError::LengthMismatch {
            what: "labels",
            got: labels.len(),
            expected: n,
        });
    }
    let per_fold: Vec<Result<Vec<f64>>> = folds
        .par_iter()
        .enumerate()
        .map(|(f, fold)| {
            let xt: Vec<Vec<f64>> = fold.train.iter().map(|&i| x[i].clone()).collect();
            let yt: Vec<bool> = fold.train.iter().map(|&i| labels[i]).collect();
            check_labels(&yt, yt.len(), &format!("training fold {f}"))?;
            let model = classifier.fit(&xt, &yt, sub_seed(seed, FIT_STREAM, f as u64))?;
            let xs: Vec<Vec<f64>> = fold.test.iter().map(|&i| x[i].clone()).collect();
            model.predict_proba(&xs)
        })
        .collect();
    let mut scores = vec![f64::NAN; n];
    let mut seen = vec![false; n];
    for (fold, s) in folds.iter().zip(per_fold) {
        for (&i, v) in fold.test.iter().zip(s?) {
            if i >= n || seen[i] {
                return Err(TwoSampleError::InvalidParameter {
                    name: "folds",
                    reason: format!("sample {i} is tested twice or does not exist"),
                });
            }
            seen[i] = true;
            scores[i] = v;
        }
    }
    if let Some(i) = seen.iter().position(|&s| !s) {
        return Err(TwoSampleError::InvalidParameter {
            name: "folds",
            reason: format!("sample {i} is never tested"),
        });
    }
    Ok(scores)
}

/// How a cross-validation's out-of-fold scores become its AUC.
///
/// Each test fold is scored by its own model, and models fitted on different training folds
/// differ (above all in their intercept) by which groups they left out. With few groups that
/// difference is not noise: leaving out a group of one class, or more rows of one class than of
/// the other, tilts the model towards the other class, so the held-out rows' scores sit low for
/// their own class, and an AUC over the pooled scores of all folds compares scores of different
/// models and falls below 0.5 where nothing tells the classes apart (the stratification bias of
/// Parker et al. 2007; Airola et al. 2011, "An experimental comparison of cross-validation
/// techniques for estimating the area under the ROC curve"). Comparing only scores of one model,
/// within each fold, removes it: under the null each fold's model is independent of its test
/// rows, so each fold's AUC has mean 0.5.
///
/// Mean AUC over 1000 null data sets, this module's logistic regression (the test
/// `within_fold_auc_is_unbiased_where_pooled_is_not`), groups with an offset of sd 0.7 in 8
/// features: 2 + 2 groups of 6 rows (two halves of four photographs), pooled 0.234, within
/// folds 0.510; 4 + 4 groups of 6, pooled 0.457, within 0.497; 2 + 2 groups of 2 and 10 rows,
/// pooled 0.104 (0.240 with `k = 2`, each fold holding one group of each class), within 0.492.
/// sklearn (`StratifiedGroupKFold` + `StandardScaler` + `LogisticRegression`, 100 sets each)
/// agrees: 4 + 4 groups pooled 0.457 ± 0.018, within 0.501 ± 0.018; 4 groups of 6 against 24
/// single rows (the camera test's layout) pooled 0.483 ± 0.014, within 0.506 ± 0.016.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AucPooling {
    /// The Mann–Whitney AUC over the pairs (one row of each class) that share a test fold:
    /// `Σ_f U_f / Σ_f n₊_f n₋_f`. `k` is clamped to the groups of the class with fewer, so that
    /// every test fold can hold both classes; a fold that holds one class adds no pair (the
    /// default).
    #[default]
    WithinFold,
    /// The AUC of all out-of-fold scores pooled (biased below 0.5 with few groups; the
    /// estimator before, kept for comparison).
    Pooled,
}

impl AucPooling {
    /// The name (as in JSON; the command line writes `-` for `_`).
    pub fn name(self) -> &'static str {
        match self {
            AucPooling::WithinFold => "within_fold",
            AucPooling::Pooled => "pooled",
        }
    }
}

/// The settings of [`classifier_test_with`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ClassifierTestOptions {
    /// Folds per repeat (default 5; clamped to the number of groups, see [`grouped_folds`], and
    /// with [`AucPooling::WithinFold`] to the groups of the class with fewer).
    pub k: usize,
    /// Cross-validations with different fold shuffles (default 5).
    pub repeats: usize,
    /// Label permutations of the p-value (default [`DEFAULT_PERMUTATIONS`]; 0: no p-value,
    /// reported as 1).
    pub permutations: usize,
    /// The seed of the fold shuffles, the permutations and the forests.
    pub seed: u64,
    /// How the out-of-fold scores become an AUC (default [`AucPooling::WithinFold`]).
    pub pooling: AucPooling,
}

impl Default for ClassifierTestOptions {
    fn default() -> Self {
        Self {
            k: 5,
            repeats: 5,
            permutations: DEFAULT_PERMUTATIONS,
            seed: 0,
            pooling: AucPooling::WithinFold,
        }
    }
}

/// The result of a classifier two-sample test.
#[derive(Debug, Clone, PartialEq)]
pub struct ClassifierTest {
    /// The mean of [`Self::repeat_aucs`]: 0.5 when the classes cannot be told apart, 1 when a
    /// classifier separates them perfectly out of fold.
    pub auc: f64,
    /// The AUC of each repeat's out-of-fold scores (pooled as [`AucPooling`] says).
    pub repeat_aucs: Vec<f64>,
    /// The permutation p-value `(1 + #{null AUC ≥ auc}) / (1 + permutations)` (one-sided: a
    /// classifier that tells the samples apart scores above 0.5).
    pub p_value: f64,
    /// The mean AUC of each permutation, in permutation order.
    pub null_aucs: Vec<f64>,
    /// The folds per repeat actually used (`k` clamped to the number of groups; the fewest over
    /// the repeats if a repeat's balancing left a fold empty, see [`grouped_folds`]).
    pub folds: usize,
    /// Groups holding both labels; their samples keep their labels in every permutation.
    pub mixed_groups: usize,
}

/// [`classifier_test_with`] with `k`, `repeats`, `seed` and [`DEFAULT_PERMUTATIONS`].
pub fn classifier_test(
    x: &[Vec<f64>],
    labels: &[bool],
    groups: &[u64],
    classifier: &Classifier,
    k: usize,
    repeats: usize,
    seed: u64,
) -> Result<ClassifierTest> {
    let options = ClassifierTestOptions {
        k,
        repeats,
        permutations: DEFAULT_PERMUTATIONS,
        seed,
        pooling: AucPooling::default(),
    };
    classifier_test_with(x, labels, groups, classifier, &options)
}

/// The classifier two-sample test of the rows `x` labelled `labels` (`true`: one sample,
/// `false`: the other), whose rows of one `groups` id are dependent.
///
/// For each repeat `r`, [`grouped_folds`]`(labels, groups, k, sub_seed(seed, REPEAT_STREAM, r))`
/// splits the data; the classifier is fitted on each training fold and scores its test fold
/// ([`out_of_fold_scores`]); the repeat's AUC is that of the pairs within each test fold
/// ([`AucPooling::WithinFold`], the default) or of the pooled scores ([`AucPooling::Pooled`]),
/// and `auc` is their mean.
///
/// The p-value permutes labels **between whole groups**: a group whose samples all carry one
/// label is one unit, and permutation `p` shuffles the labels of these units (by
/// `sub_seed(seed, PERMUTATION_STREAM, p)`), keeping how many groups each class has; the
/// whole cross-validation (folds re-drawn from the permuted labels with the same repeat seeds)
/// gives the permutation's mean AUC. This is the correct null when samples within a group are
/// dependent. A group holding both labels (which should not happen when a group is one
/// photograph or one synthetic source) cannot be given one label: its samples keep their own
/// labels in every permutation, and their number is reported as `mixed_groups`.
///
/// A forest fitted in fold `f` of repeat `r` under labelling `p` (0: the observed labels,
/// `1 + i`: permutation `i`) is grown from `sub_seed(s, FIT_STREAM, f)` with `s =
/// sub_seed(sub_seed(seed, FIT_STREAM, forest.seed), p·repeats + r, 0)`. Repeats and permutations run in parallel and are combined in order:
/// the result depends on the seeds only, not on the thread count. The cost is `(1 +
/// permutations) · repeats · k` fits.
///
/// Errors: inputs of other lengths, non-finite features, one class, fewer than 2 groups of a
/// class, `repeats = 0`, a training fold of one class, or (within folds) no test fold that
/// holds both classes.
pub fn classifier_test_with(
    x: &[Vec<f64>],
    labels: &[bool],
    groups: &[u64],
    classifier: &Classifier,
    options: &ClassifierTestOptions,
) -> Result<ClassifierTest> {
    let n = x.len();
    check_features(x, None)?;
    check_labels(labels, n, "labels")?;
    if groups.len() != n {
        return Err(TwoSampleError::LengthMismatch {
            what: "groups",
            got: groups.len(),
            expected: n,
        });
    }
    if options.repeats == 0 {
        return Err(TwoSampleError::InvalidParameter {
            name: "repeats",
            reason: "at least one repeat is needed".into(),
        });
    }
    let group_label = group_labels(groups, labels);
    for label in [false, true] {
        let got = groups_with(groups, labels, label);
        if got < 2 {
            return Err(TwoSampleError::TooFewGroups {
                label,
                got,
                needed: 2,
            });
        }
    }
    let mixed_groups = group_label.values().filter(|l| l.is_none()).count();
    let fit_base = match classifier {
        Classifier::Forest(rf) => sub_seed(options.seed, FIT_STREAM, rf.seed),
        Classifier::Logistic(_) => 0,
    };

    // The mean AUC over repeats for one labelling (p = 0 observed, p ≥ 1 permuted).
    let evaluate = |p: usize, labels: &[bool]| -> Result<f64> {
        let aucs = repeat_aucs(x, labels, groups, classifier, options, fit_base, p)?;
        Ok(aucs.iter().map(|a| a.0).sum::<f64>() / aucs.len() as f64)
    };
    let (observed, fold_counts): (Vec<f64>, Vec<usize>) =
        repeat_aucs(x, labels, groups, classifier, options, fit_base, 0)?
            .into_iter()
            .unzip();
    let auc = observed.iter().sum::<f64>() / observed.len() as f64;

    let null: Vec<Result<f64>> = (0..options.permutations)
        .into_par_iter()
        .map(|i| {
            let permuted = permuted_labels(labels, groups, &group_label, options.seed, i);
            evaluate(i + 1, &permuted)
        })
        .collect();
    let null_aucs = null.into_iter().collect::<Result<Vec<f64>>>()?;
    let exceed = null_aucs.iter().filter(|&&a| a >= auc).count();
    Ok(ClassifierTest {
        auc,
        repeat_aucs: observed,
        p_value: (1 + exceed) as f64 / (1 + options.permutations) as f64,
        null_aucs,
        folds: fold_counts.into_iter().min().unwrap_or(0),
        mixed_groups,
    })
}

/// Each group's label, `None` for a group holding both labels; in group-id order.
fn group_labels(groups: &[u64], labels: &[bool]) -> BTreeMap<u64, Option<bool>> {
    let mut m: BTreeMap<u64, Option<bool>> = BTreeMap::new();
    for (&g, &l) in groups.iter().zip(labels) {
        m.entry(g)
            .and_modify(|e| {
                if *e != Some(l) {
                    *e = None;
                }
            })
            .or_insert(Some(l));
    }
    m
}

/// Permutation `i`'s labels: the labels of the pure groups (`group_label` `Some`) shuffled
/// among them by `sub_seed(seed, PERMUTATION_STREAM, i)` (in group-id order), each sample taking
/// its group's new label; samples of mixed groups keep theirs.
fn permuted_labels(
    labels: &[bool],
    groups: &[u64],
    group_label: &BTreeMap<u64, Option<bool>>,
    seed: u64,
    i: usize,
) -> Vec<bool> {
    let pure: Vec<(u64, bool)> = group_label
        .iter()
        .filter_map(|(&g, l)| l.map(|l| (g, l)))
        .collect();
    let mut shuffled: Vec<bool> = pure.iter().map(|&(_, l)| l).collect();
    let mut rng = rng_for(seed, PERMUTATION_STREAM, i as u64);
    for a in (1..shuffled.len()).rev() {
        let b = rng.random_range(0..=a);
        shuffled.swap(a, b);
    }
    let new_label: BTreeMap<u64, bool> = pure.iter().map(|&(g, _)| g).zip(shuffled).collect();
    groups
        .iter()
        .zip(labels)
        .map(|(g, &l)| new_label.get(g).copied().unwrap_or(l))
        .collect()
}

/// The number of groups with at least one sample labelled `label`.
fn groups_with(groups: &[u64], labels: &[bool], label: bool) -> usize {
    groups
        .iter()
        .zip(labels)
        .filter(|&(_, &l)| l == label)
        .map(|(&g, _)| g)
        .collect::<BTreeSet<u64>>()
        .len()
}

/// The AUC of each repeat's out-of-fold scores under labelling `p`, with its number of folds.
fn repeat_aucs(
    x: &[Vec<f64>],
    labels: &[bool],
    groups: &[u64],
    classifier: &Classifier,
    options: &ClassifierTestOptions,
    fit_base: u64,
    p: usize,
) -> Result<Vec<(f64, usize)>> {
    // Within folds, every test fold must be able to hold both classes (the caller has checked
    // that each class has at least 2 groups).
    let k = match options.pooling {
        AucPooling::Pooled => options.k,
        AucPooling::WithinFold => options
            .k
            .min(groups_with(groups, labels, false))
            .min(groups_with(groups, labels, true)),
    };
    let per: Vec<Result<(f64, usize)>> = (0..options.repeats)
        .into_par_iter()
        .map(|r| {
            let folds = grouped_folds(
                labels,
                groups,
                k,
                sub_seed(options.seed, REPEAT_STREAM, r as u64),
            )?;
            let fit_seed = sub_seed(fit_base, (p * options.repeats + r) as u64, 0);
            let scores = out_of_fold_scores(x, labels, &folds, classifier, fit_seed)
                .map_err(|e| in_repeat(e, r))?;
            let auc = match options.pooling {
                AucPooling::Pooled => roc_auc(&scores, labels)?,
                AucPooling::WithinFold => {
                    within_fold_auc(&scores, labels, &folds).map_err(|e| in_repeat(e, r))?
                }
            };
            Ok((auc, folds.len()))
        })
        .collect();
    per.into_iter().collect()
}

/// `Σ_f U_f / Σ_f n₊_f n₋_f` over the test folds `f` that hold both classes ([`roc_auc`] of
/// the fold's scores is `U_f / (n₊_f n₋_f)`).
///
/// Errors: `labels` not of the length of `scores`, a test index beyond them, or no test fold
/// that holds both classes.
pub fn within_fold_auc(scores: &[f64], labels: &[bool], folds: &[Fold]) -> Result<f64> {
    if labels.len() != scores.len() {
        return Err(TwoSampleError::LengthMismatch {
            what: "labels",
            got: labels.len(),
            expected: scores.len(),
        });
    }
    if let Some(&i) = folds
        .iter()
        .flat_map(|f| &f.test)
        .find(|&&i| i >= scores.len())
    {
        return Err(TwoSampleError::InvalidParameter {
            name: "folds",
            reason: format!("test sample {i} does not exist ({} scores)", scores.len()),
        });
    }
    let (mut u, mut pairs) = (0.0, 0.0);
    for fold in folds {
        let s: Vec<f64> = fold.test.iter().map(|&i| scores[i]).collect();
        let l: Vec<bool> = fold.test.iter().map(|&i| labels[i]).collect();
        let pos = l.iter().filter(|&&v| v).count() as f64;
        let n = pos * (l.len() as f64 - pos);
        if n == 0.0 {
            continue;
        }
        u += roc_auc(&s, &l)? * n;
        pairs += n;
    }
    if pairs == 0.0 {
        return Err(TwoSampleError::InvalidParameter {
            name: "folds",
            reason: format!(
                "none of the {} test folds holds both classes: no pair to compare within a fold",
                folds.len()
            ),
        });
    }
    Ok(u / pairs)
}

/// Names the repeat in a one-class training fold error.
fn in_repeat(e: TwoSampleError, r: usize) -> TwoSampleError {
    match e {
        TwoSampleError::OneClass { what, label } => TwoSampleError::OneClass {
            what: format!("{what} of repeat {r}"),
            label,
        },
        e => e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn permutations_move_whole_groups_and_keep_mixed_ones() {
        // Groups 0..8 of 3 samples, labels by group; group 9 mixed.
        let mut groups: Vec<u64> = (0..27).map(|i| i / 3).collect();
        let mut labels: Vec<bool> = groups.iter().map(|&g| g % 3 == 0).collect();
        groups.extend([9, 9, 9]);
        labels.extend([true, false, true]);
        let gl = group_labels(&groups, &labels);
        let mut changed = 0;
        for i in 0..50 {
            let p = permuted_labels(&labels, &groups, &gl, 11, i);
            let pg = group_labels(&groups, &p);
            // Pure groups stay pure, the mixed one keeps its labels.
            assert!(pg.iter().all(|(&g, l)| (g == 9) == l.is_none()));
            assert_eq!(&p[27..], &labels[27..]);
            // As many groups of each class as before.
            let pos = pg.values().filter(|&&l| l == Some(true)).count();
            assert_eq!(pos, 3);
            changed += usize::from(p != labels);
        }
        assert!(changed > 40);
    }
}
