//! A random forest of CART classification trees (Gini impurity, continuous features).

use rand::Rng;
use rayon::prelude::*;

use super::logistic::check_width;
use super::{Result, TwoSampleError, check_features, check_labels, rng_for};

/// The stream of [`sub_seed`](super::sub_seed) of tree `t`'s bootstrap and feature draws.
pub const TREE_STREAM: u64 = 0x7472_6565; // "tree"

/// Two values closer than this are one value to the split search (sklearn's
/// `FEATURE_THRESHOLD`).
const FEATURE_THRESHOLD: f64 = 1e-7;

/// A random forest classifier with sklearn's `RandomForestClassifier` defaults and algorithm:
/// each tree is grown on a bootstrap sample (`n` draws with replacement, the draw counts as
/// sample weights) by CART with Gini impurity, trying at each node `max_features` features that
/// are not constant in the node, drawn at random without replacement (constant ones are skipped
/// and not counted), every threshold halfway between consecutive distinct values (at least
/// `1e-7` apart) that leaves `min_samples_leaf` samples on each side, and the split of largest
/// impurity decrease (first found on ties); a node is a leaf when it is pure, has fewer than 2
/// samples (or `2 · min_samples_leaf`), reaches `max_depth`, or has no valid split. A leaf's
/// value is its weighted fraction of positives; [`ForestModel::predict_proba`] is the mean over
/// trees.
///
/// Tree `t` draws from its own generator, seeded by [`sub_seed`](super::sub_seed)`(seed,
/// TREE_STREAM, t)`; trees are grown in parallel with rayon and kept in index order, so a
/// forest depends on the seed only, never on the thread count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RandomForest {
    /// The number of trees (default 200).
    pub trees: usize,
    /// The greatest depth of a tree (`None`, the default: grow until the leaves are pure or too
    /// small to split).
    pub max_depth: Option<usize>,
    /// The fewest (distinct) training samples in a leaf (default 1).
    pub min_samples_leaf: usize,
    /// The features tried per split (`None`, the default: `⌊√d⌋`, at least 1).
    pub max_features: Option<usize>,
    /// Grow each tree on a bootstrap sample (default `true`) or on all samples.
    pub bootstrap: bool,
    /// The seed of the bootstrap samples and feature draws.
    pub seed: u64,
}

impl Default for RandomForest {
    fn default() -> Self {
        Self {
            trees: 200,
            max_depth: None,
            min_samples_leaf: 1,
            max_features: None,
            bootstrap: true,
            seed: 0,
        }
    }
}

/// One node of a tree: a split (`feature < u32::MAX`) or a leaf.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Node {
    /// The feature tested, `u32::MAX` for a leaf.
    feature: u32,
    /// Rows with `x[feature] ≤ threshold` go to `left`, others to `right`.
    threshold: f64,
    left: u32,
    right: u32,
    /// A leaf's fraction of positives.
    value: f64,
}

const LEAF: u32 = u32::MAX;

/// A fitted [`RandomForest`].
#[derive(Debug, Clone, PartialEq)]
pub struct ForestModel {
    trees: Vec<Vec<Node>>,
    features: usize,
}

impl RandomForest {
    /// The features tried per split for `d` features.
    pub fn features_per_split(&self, d: usize) -> usize {
        self.max_features
            .unwrap_or_else(|| ((d as f64).sqrt() as usize).max(1))
    }

    /// Grows the forest on rows `x` (equal lengths, finite values) with labels `y`, which must
    /// hold both classes.
    pub fn fit(&self, x: &[Vec<f64>], y: &[bool]) -> Result<ForestModel> {
        let d = check_features(x, None)?;
        check_labels(y, x.len(), "random forest labels")?;
        if self.trees == 0 {
            return Err(invalid("trees", "must be at least 1".into()));
        }
        if self.min_samples_leaf == 0 {
            return Err(invalid("min_samples_leaf", "must be at least 1".into()));
        }
        if self.max_depth == Some(0) {
            return Err(invalid("max_depth", "must be at least 1 (or None)".into()));
        }
        let mtry = self.features_per_split(d);
        if mtry == 0 || mtry > d {
            return Err(invalid(
                "max_features",
                format!("{mtry} is not between 1 and the {d} features"),
            ));
        }
        if d > LEAF as usize || x.len() > u32::MAX as usize {
            return Err(invalid("x", "too many rows or features".into()));
        }
        // Column-major copy: the split search reads one feature over a node's samples.
        let cols: Vec<Vec<f64>> = (0..d).map(|j| x.iter().map(|r| r[j]).collect()).collect();
        let data = Data {
            cols: &cols,
            y,
            mtry,
            opts: self,
        };
        let trees = (0..self.trees)
            .into_par_iter()
            .map(|t| data.grow(t as u64))
            .collect();
        Ok(ForestModel { trees, features: d })
    }
}

fn invalid(name: &'static str, reason: String) -> TwoSampleError {
    TwoSampleError::InvalidParameter { name, reason }
}

struct Data<'a> {
    cols: &'a [Vec<f64>],
    y: &'a [bool],
    mtry: usize,
    opts: &'a RandomForest,
}

/// A node waiting to be grown: its range of `samples`, depth and index in the tree.
struct Pending {
    start: usize,
    end: usize,
    depth: usize,
    node: usize,
}

impl Data<'_> {
    fn grow(&self, t: u64) -> Vec<Node> {
        let mut rng = rng_for(self.opts.seed, TREE_STREAM, t);
        let n = self.y.len();
        let mut weight = vec![0.0f64; n];
        if self.opts.bootstrap {
            for _ in 0..n {
                weight[rng.random_range(0..n)] += 1.0;
            }
        } else {
            weight.fill(1.0);
        }
        self.grow_weighted(&weight, &mut rng)
    }

    /// One tree on the samples of positive `weight` (their weights in every class count).
    fn grow_weighted(&self, weight: &[f64], rng: &mut rand_pcg::Pcg64Mcg) -> Vec<Node> {
        let n = self.y.len();
        let d = self.cols.len();
        let mut samples: Vec<u32> = (0..n as u32)
            .filter(|&i| weight[i as usize] > 0.0)
            .collect();
        let mut nodes = vec![leaf(0.0)];
        let mut stack = vec![Pending {
            start: 0,
            end: samples.len(),
            depth: 0,
            node: 0,
        }];
        let mut features: Vec<usize> = (0..d).collect();
        let mut sorted: Vec<(f64, u32)> = Vec::with_capacity(samples.len());
        while let Some(p) = stack.pop() {
            let idx = &samples[p.start..p.end];
            let (wp, wt) = idx.iter().fold((0.0, 0.0), |(wp, wt), &i| {
                let w = weight[i as usize];
                (wp + if self.y[i as usize] { w } else { 0.0 }, wt + w)
            });
            let frac = wp / wt;
            let impurity = 2.0 * frac * (1.0 - frac);
            let count = p.end - p.start;
            let is_leaf = self.opts.max_depth.is_some_and(|m| p.depth >= m)
                || count < 2
                || count < 2 * self.opts.min_samples_leaf
                || impurity <= f64::EPSILON;
            let split = if is_leaf {
                None
            } else {
                self.best_split(idx, weight, &mut features, &mut sorted, rng)
            };
            let Some((feature, threshold)) = split else {
                nodes[p.node] = leaf(frac);
                continue;
            };
            // Partition the range: x ≤ threshold first.
            let col = &self.cols[feature];
            let range = &mut samples[p.start..p.end];
            let mut mid = 0;
            for k in 0..range.len() {
                if col[range[k] as usize] <= threshold {
                    range.swap(mid, k);
                    mid += 1;
                }
            }
            let (left, right) = (nodes.len(), nodes.len() + 1);
            nodes.push(leaf(0.0));
            nodes.push(leaf(0.0));
            nodes[p.node] = Node {
                feature: feature as u32,
                threshold,
                left: left as u32,
                right: right as u32,
                value: frac,
            };
            let depth = p.depth + 1;
            stack.push(Pending {
                start: p.start + mid,
                end: p.end,
                depth,
                node: right,
            });
            stack.push(Pending {
                start: p.start,
                end: p.start + mid,
                depth,
                node: left,
            });
        }
        nodes
    }

    /// The best (feature, threshold) over `mtry` non-constant features drawn without
    /// replacement, or `None` if no feature has a valid split.
    fn best_split(
        &self,
        idx: &[u32],
        weight: &[f64],
        features: &mut [usize],
        sorted: &mut Vec<(f64, u32)>,
        rng: &mut rand_pcg::Pcg64Mcg,
    ) -> Option<(usize, f64)> {
        let d = features.len();
        let min_leaf = self.opts.min_samples_leaf;
        let mut best: Option<(f64, usize, f64)> = None;
        let mut tried = 0;
        for drawn in 0..d {
            if tried == self.mtry {
                break;
            }
            let pick = rng.random_range(drawn..d);
            features.swap(drawn, pick);
            let f = features[drawn];
            let col = &self.cols[f];
            sorted.clear();
            sorted.extend(idx.iter().map(|&i| (col[i as usize], i)));
            sorted.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
            let (lo, hi) = (sorted[0].0, sorted[sorted.len() - 1].0);
            if hi <= lo + FEATURE_THRESHOLD {
                continue; // constant in this node: not counted
            }
            tried += 1;
            let (tot_p, tot_w) = sorted.iter().fold((0.0, 0.0), |(p, w), &(_, i)| {
                let wi = weight[i as usize];
                (p + if self.y[i as usize] { wi } else { 0.0 }, w + wi)
            });
            let (mut lp, mut lw) = (0.0, 0.0);
            let m = sorted.len();
            for k in 0..m - 1 {
                let i = sorted[k].1 as usize;
                lw += weight[i];
                if self.y[i] {
                    lp += weight[i];
                }
                if sorted[k + 1].0 <= sorted[k].0 + FEATURE_THRESHOLD {
                    continue;
                }
                if k + 1 < min_leaf || m - k - 1 < min_leaf {
                    continue;
                }
                let (rp, rw) = (tot_p - lp, tot_w - lw);
                let (ln, rn) = (lw - lp, rw - rp);
                // Gini's proxy: Σ_classes count² / weight on each side (larger is better).
                let proxy = (lp * lp + ln * ln) / lw + (rp * rp + rn * rn) / rw;
                if best.is_none_or(|b| proxy > b.0) {
                    let (a, b) = (sorted[k].0, sorted[k + 1].0);
                    let mut thr = a / 2.0 + b / 2.0;
                    if thr == b || thr.is_infinite() {
                        thr = a;
                    }
                    best = Some((proxy, f, thr));
                }
            }
        }
        best.map(|(_, f, t)| (f, t))
    }
}

fn leaf(value: f64) -> Node {
    Node {
        feature: LEAF,
        threshold: 0.0,
        left: 0,
        right: 0,
        value,
    }
}

impl ForestModel {
    /// The number of features.
    pub fn features(&self) -> usize {
        self.features
    }

    /// The number of trees.
    pub fn trees(&self) -> usize {
        self.trees.len()
    }

    /// The number of nodes (splits and leaves) of each tree.
    pub fn node_counts(&self) -> Vec<usize> {
        self.trees.iter().map(Vec::len).collect()
    }

    /// The mean over trees of the leaf fraction of positives for one row. Panics if its length
    /// is not [`Self::features`].
    pub fn predict_proba_row(&self, row: &[f64]) -> f64 {
        assert_eq!(row.len(), self.features, "row length");
        let sum: f64 = self
            .trees
            .iter()
            .map(|nodes| {
                let mut k = 0;
                loop {
                    let nd = &nodes[k];
                    if nd.feature == LEAF {
                        break nd.value;
                    }
                    k = if row[nd.feature as usize] <= nd.threshold {
                        nd.left
                    } else {
                        nd.right
                    } as usize;
                }
            })
            .sum();
        sum / self.trees.len() as f64
    }

    /// The probability of the positive class for each row of `x` (sklearn's
    /// `predict_proba(x)[:, 1]`).
    pub fn predict_proba(&self, x: &[Vec<f64>]) -> Result<Vec<f64>> {
        check_width(x, self.features)?;
        Ok(x.par_iter().map(|r| self.predict_proba_row(r)).collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_single_split_separates_a_threshold_problem() {
        let x: Vec<Vec<f64>> = (0..20).map(|i| vec![i as f64, 0.0]).collect();
        let y: Vec<bool> = (0..20).map(|i| i >= 10).collect();
        let f = RandomForest {
            trees: 5,
            bootstrap: false,
            max_features: Some(2),
            ..Default::default()
        }
        .fit(&x, &y)
        .unwrap();
        for (r, &l) in x.iter().zip(&y) {
            assert_eq!(f.predict_proba_row(r), if l { 1.0 } else { 0.0 });
        }
        // The threshold is halfway: 9.5.
        assert_eq!(f.trees[0][0].threshold, 9.5);
        assert_eq!(f.trees[0].len(), 3);
    }

    #[test]
    fn same_seed_same_forest_other_seed_other_forest() {
        let x: Vec<Vec<f64>> = (0..60)
            .map(|i| {
                vec![
                    (i as f64 * 0.7).sin(),
                    (i as f64 * 1.3).cos(),
                    i as f64 % 7.0,
                ]
            })
            .collect();
        let y: Vec<bool> = (0..60).map(|i| (i * 31) % 11 < 5).collect();
        let rf = RandomForest {
            trees: 10,
            seed: 4,
            ..Default::default()
        };
        assert_eq!(rf.fit(&x, &y).unwrap(), rf.fit(&x, &y).unwrap());
        let other = RandomForest { seed: 5, ..rf };
        assert_ne!(rf.fit(&x, &y).unwrap(), other.fit(&x, &y).unwrap());
    }

    /// Bootstrap counts are weights: a tree grown with integer weights is the tree grown on the
    /// rows repeated that many times (same draws, same splits, same leaf values).
    #[test]
    fn weights_are_repeated_rows() {
        let x: Vec<Vec<f64>> = (0..40)
            .map(|i| {
                let t = i as f64;
                vec![(t * 0.7).sin(), (t * 1.3).cos(), (t * 0.29).sin() * 3.0]
            })
            .collect();
        let y: Vec<bool> = (0..40).map(|i| (i * 31) % 11 < 5).collect();
        let counts: Vec<usize> = (0..40).map(|i| (i * 7) % 4).collect();
        let (mut xr, mut yr) = (vec![], vec![]);
        for i in 0..40 {
            for _ in 0..counts[i] {
                xr.push(x[i].clone());
                yr.push(y[i]);
            }
        }
        let opts = RandomForest {
            trees: 1,
            bootstrap: false,
            max_features: Some(2),
            ..Default::default()
        };
        let grow = |x: &[Vec<f64>], y: &[bool], w: &[f64]| {
            let cols: Vec<Vec<f64>> = (0..3).map(|j| x.iter().map(|r| r[j]).collect()).collect();
            let data = Data {
                cols: &cols,
                y,
                mtry: 2,
                opts: &opts,
            };
            let nodes = data.grow_weighted(w, &mut rng_for(9, TREE_STREAM, 0));
            ForestModel {
                trees: vec![nodes],
                features: 3,
            }
        };
        let w: Vec<f64> = counts.iter().map(|&c| c as f64).collect();
        let weighted = grow(&x, &y, &w);
        let repeated = grow(&xr, &yr, &vec![1.0; xr.len()]);
        assert!(weighted.trees[0].len() > 5);
        for r in &x {
            assert_eq!(weighted.predict_proba_row(r), repeated.predict_proba_row(r));
        }
    }

    #[test]
    fn invalid_parameters_are_named() {
        let x = vec![vec![0.0], vec![1.0]];
        let y = [false, true];
        let bad = |rf: RandomForest| match rf.fit(&x, &y) {
            Err(TwoSampleError::InvalidParameter { name, .. }) => name,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            bad(RandomForest {
                trees: 0,
                ..Default::default()
            }),
            "trees"
        );
        assert_eq!(
            bad(RandomForest {
                max_features: Some(2),
                ..Default::default()
            }),
            "max_features"
        );
    }
}
