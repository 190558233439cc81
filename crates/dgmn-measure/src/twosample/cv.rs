//! Stratified k-fold cross-validation that never splits a group.

use std::collections::BTreeMap;

use rand::Rng;

use super::{Result, TwoSampleError, rng_for};

/// The stream of [`sub_seed`](super::sub_seed) of [`grouped_folds`]' shuffle of the groups.
pub const FOLD_STREAM: u64 = 0x666f_6c64; // "fold"

/// One fold of a cross-validation: the sample indices to train on and to test on, each in
/// increasing order, disjoint, together every sample.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Fold {
    /// The training samples.
    pub train: Vec<usize>,
    /// The test samples.
    pub test: Vec<usize>,
}

/// Splits samples with `labels` and `groups` (one each per sample) into at most `k` folds such
/// that every group lies wholly in one test fold and the classes are balanced across folds as
/// far as whole groups allow: sklearn's `StratifiedGroupKFold(shuffle=True)` heuristic. The
/// groups are shuffled (by [`sub_seed`](super::sub_seed)`(seed, FOLD_STREAM, 0)`), stably sorted
/// by how unevenly their samples fall into the two classes (most uneven first), and each is
/// put in the fold that then has the smallest mean over classes of the standard deviation
/// across folds of the fold's share of the class (within sklearn's `isclose` tolerance, the
/// fold with fewer samples; then the lowest fold).
///
/// `k` larger than the number of distinct groups is **clamped** to it (so the returned `Vec`
/// is shorter than `k`: its length is the number of folds); a fold left without test samples is
/// dropped likewise. Every sample is in exactly one test fold.
///
/// Errors: `k < 2`, no samples, `groups` not of the length of `labels`, or fewer than 2 groups.
pub fn grouped_folds(labels: &[bool], groups: &[u64], k: usize, seed: u64) -> Result<Vec<Fold>> {
    if k < 2 {
        return Err(TwoSampleError::InvalidParameter {
            name: "k",
            reason: format!("{k} folds; at least 2 are needed"),
        });
    }
    if labels.is_empty() {
        return Err(TwoSampleError::Empty { what: "labels" });
    }
    if groups.len() != labels.len() {
        return Err(TwoSampleError::LengthMismatch {
            what: "groups",
            got: groups.len(),
            expected: labels.len(),
        });
    }
    // Groups in increasing id order, with their sample counts per class [false, true].
    let mut index: BTreeMap<u64, usize> = BTreeMap::new();
    for &g in groups {
        index.entry(g).or_insert(0);
    }
    // Number by sorted id, so that the result does not depend on the order of appearance.
    for (rank, v) in index.values_mut().enumerate() {
        *v = rank;
    }
    let n_groups = index.len();
    if n_groups < 2 {
        return Err(TwoSampleError::InvalidParameter {
            name: "groups",
            reason: format!("{n_groups} distinct group(s); at least 2 are needed for folds"),
        });
    }
    let group_of: Vec<usize> = groups.iter().map(|g| index[g]).collect();
    let mut counts = vec![[0usize; 2]; n_groups];
    for (&g, &l) in group_of.iter().zip(labels) {
        counts[g][usize::from(l)] += 1;
    }
    let class_total = [
        labels.iter().filter(|&&l| !l).count(),
        labels.iter().filter(|&&l| l).count(),
    ];
    let k = k.min(n_groups);

    let mut order: Vec<usize> = (0..n_groups).collect();
    let mut rng = rng_for(seed, FOLD_STREAM, 0);
    for i in (1..n_groups).rev() {
        let j = rng.random_range(0..=i);
        order.swap(i, j);
    }
    // The standard deviation of a group's two class counts is |c0 − c1| / 2: most uneven first.
    order.sort_by_key(|&g| std::cmp::Reverse(counts[g][0].abs_diff(counts[g][1])));

    let mut fold_counts = vec![[0usize; 2]; k];
    let mut fold_of_group = vec![0usize; n_groups];
    for &g in &order {
        let best = best_fold(&mut fold_counts, &class_total, counts[g]);
        fold_counts[best][0] += counts[g][0];
        fold_counts[best][1] += counts[g][1];
        fold_of_group[g] = best;
    }
    Ok((0..k)
        .filter_map(|f| {
            let (test, train): (Vec<usize>, Vec<usize>) =
                (0..labels.len()).partition(|&i| fold_of_group[group_of[i]] == f);
            (!test.is_empty()).then_some(Fold { train, test })
        })
        .collect())
}

/// sklearn's `_find_best_fold`: the fold whose choice minimises the mean over classes of the
/// standard deviation across folds of `fold count / class total`; near-ties (numpy's `isclose`)
/// go to the fold with fewer samples.
fn best_fold(fold_counts: &mut [[usize; 2]], class_total: &[usize; 2], add: [usize; 2]) -> usize {
    let k = fold_counts.len() as f64;
    let mut best = 0;
    let mut min_eval = f64::INFINITY;
    let mut min_samples = usize::MAX;
    for i in 0..fold_counts.len() {
        fold_counts[i][0] += add[0];
        fold_counts[i][1] += add[1];
        let mut eval = 0.0;
        let mut classes = 0.0;
        for c in 0..2 {
            if class_total[c] == 0 {
                continue;
            }
            let t = class_total[c] as f64;
            let mean = fold_counts.iter().map(|f| f[c] as f64 / t).sum::<f64>() / k;
            let var = fold_counts
                .iter()
                .map(|f| (f[c] as f64 / t - mean).powi(2))
                .sum::<f64>()
                / k;
            eval += var.sqrt();
            classes += 1.0;
        }
        let eval = eval / classes;
        fold_counts[i][0] -= add[0];
        fold_counts[i][1] -= add[1];
        let samples = fold_counts[i][0] + fold_counts[i][1];
        let close = (eval - min_eval).abs() <= 1e-8 + 1e-5 * min_eval.abs();
        if eval < min_eval || (close && samples < min_samples) {
            min_eval = eval;
            min_samples = samples;
            best = i;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_groups_make_balanced_folds() {
        // 20 groups of 3, half of each class, 5 folds: 4 groups (2 per class) per fold.
        let groups: Vec<u64> = (0..60).map(|i| i / 3).collect();
        let labels: Vec<bool> = groups.iter().map(|g| g % 2 == 0).collect();
        let folds = grouped_folds(&labels, &groups, 5, 7).unwrap();
        assert_eq!(folds.len(), 5);
        for f in &folds {
            assert_eq!(f.test.len(), 12);
            assert_eq!(f.test.iter().filter(|&&i| labels[i]).count(), 6);
        }
    }

    #[test]
    fn k_is_clamped_to_the_groups() {
        let groups = [1u64, 1, 2, 2, 3];
        let labels = [true, true, false, false, true];
        let folds = grouped_folds(&labels, &groups, 10, 0).unwrap();
        assert_eq!(folds.len(), 3);
        assert!(matches!(
            grouped_folds(&labels, &[1; 5], 2, 0),
            Err(TwoSampleError::InvalidParameter { name: "groups", .. })
        ));
        assert!(matches!(
            grouped_folds(&labels, &groups, 1, 0),
            Err(TwoSampleError::InvalidParameter { name: "k", .. })
        ));
    }

    #[test]
    fn the_seed_shuffles() {
        let groups: Vec<u64> = (0..40).collect();
        let labels: Vec<bool> = (0..40).map(|i| i % 2 == 0).collect();
        let a = grouped_folds(&labels, &groups, 4, 1).unwrap();
        let b = grouped_folds(&labels, &groups, 4, 2).unwrap();
        assert_eq!(a, grouped_folds(&labels, &groups, 4, 1).unwrap());
        assert_ne!(a, b);
    }
}
