//! The two-sample module against SciPy and scikit-learn goldens
//! (fixtures/measure/twosample_goldens.json, made by tools/twosample_goldens.py), and the
//! properties of the grouped cross-validation and the classifier test.

use std::sync::OnceLock;

use dgmn_measure::twosample::{
    AucPooling, Classifier, ClassifierTestOptions, Fold, KsMethod, LogisticRegression,
    RandomForest, Standardizer, TwoSampleError, classifier_test_with, grouped_folds, ks_2samp,
    out_of_fold_scores, roc_auc, within_fold_auc,
};
use proptest::prelude::*;
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde_json::Value;

fn goldens() -> &'static Value {
    static G: OnceLock<Value> = OnceLock::new();
    G.get_or_init(|| {
        let path = format!(
            "{}/../../fixtures/measure/twosample_goldens.json",
            env!("CARGO_MANIFEST_DIR")
        );
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
        serde_json::from_str(&text).unwrap()
    })
}

fn cases(key: &str) -> &'static [Value] {
    goldens()[key].as_array().unwrap()
}

fn vec_f64(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn vec_bool(v: &Value) -> Vec<bool> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_bool().unwrap())
        .collect()
}

fn matrix(v: &Value) -> Vec<Vec<f64>> {
    v.as_array().unwrap().iter().map(vec_f64).collect()
}

/// A stored sample, or the script's Weyl formula `((i·mult + add) mod 2³²) / 2³² · scale + shift`.
fn sample(v: &Value) -> Vec<f64> {
    if v.is_array() {
        return vec_f64(v);
    }
    let n = v["n"].as_u64().unwrap();
    let (mult, add) = (v["mult"].as_u64().unwrap(), v["add"].as_u64().unwrap());
    let (scale, shift) = (v["scale"].as_f64().unwrap(), v["shift"].as_f64().unwrap());
    (0..n)
        .map(|i| {
            let u = (i.wrapping_mul(mult).wrapping_add(add) % (1 << 32)) as f64 / 4294967296.0;
            u * scale + shift
        })
        .collect()
}

fn rel_err(a: f64, b: f64) -> f64 {
    if a == b {
        0.0
    } else {
        (a - b).abs() / b.abs().max(1e-300)
    }
}

#[test]
fn ks_matches_scipy_ks_2samp() {
    let (mut worst_exact, mut worst_asym) = (0.0f64, 0.0f64);
    let mut methods = [0usize; 2];
    for c in cases("ks") {
        let name = c["name"].as_str().unwrap();
        let (a, b) = (sample(&c["a"]), sample(&c["b"]));
        let r = ks_2samp(&a, &b).unwrap();
        let (d, p) = (c["statistic"].as_f64().unwrap(), c["p"].as_f64().unwrap());
        assert_eq!(r.statistic, d, "{name}: D {} vs scipy {d}", r.statistic);
        let asym = c["method"].as_str().unwrap() == "asymp";
        assert_eq!(r.method == KsMethod::Asymptotic, asym, "{name}: method");
        let e = rel_err(r.p_value, p);
        if asym {
            methods[1] += 1;
            worst_asym = worst_asym.max(e);
            assert!(
                e < 1e-9,
                "{name}: p {} vs scipy {p} (rel {e:.1e})",
                r.p_value
            );
        } else {
            methods[0] += 1;
            worst_exact = worst_exact.max(e);
            assert!(
                e < 1e-12,
                "{name}: p {} vs scipy {p} (rel {e:.1e})",
                r.p_value
            );
        }
        // The test is symmetric in its samples.
        let s = ks_2samp(&b, &a).unwrap();
        assert_eq!(s.statistic, r.statistic, "{name}: swapped D");
        assert!(rel_err(s.p_value, r.p_value) < 1e-12, "{name}: swapped p");
    }
    assert!(methods[0] >= 20 && methods[1] >= 9, "{methods:?}");
    eprintln!("ks: worst relative p error exact {worst_exact:.1e}, asymptotic {worst_asym:.1e}");
}

#[test]
fn roc_auc_matches_sklearn_with_ties() {
    let mut worst = 0.0f64;
    for c in cases("auc") {
        let name = c["name"].as_str().unwrap();
        let (s, l) = (vec_f64(&c["scores"]), vec_bool(&c["labels"]));
        let auc = roc_auc(&s, &l).unwrap();
        let want = c["auc"].as_f64().unwrap();
        worst = worst.max((auc - want).abs());
        assert!(
            (auc - want).abs() < 1e-14,
            "{name}: {auc} vs sklearn {want}"
        );
    }
    eprintln!("auc: worst absolute error {worst:.1e}");
}

#[test]
fn logistic_regression_matches_sklearn() {
    let (mut worst_lbfgs, mut worst_newton, mut worst_scaler, mut worst_proba) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    for c in cases("logistic") {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (matrix(&c["x"]), vec_bool(&c["y"]));
        let scaler = Standardizer::fit(&x).unwrap();
        for (ours, theirs) in [
            (&scaler.mean, vec_f64(&c["scaler_mean"])),
            (&scaler.scale, vec_f64(&c["scaler_scale"])),
        ] {
            for (a, b) in ours.iter().zip(&theirs) {
                let e = (a - b).abs() / b.abs().max(1.0);
                worst_scaler = worst_scaler.max(e);
                assert!(e < 1e-13, "{name}: scaler {a} vs {b}");
            }
        }
        let xs = scaler.transform(&x).unwrap();
        for f in c["fits"].as_array().unwrap() {
            let cc = f["c"].as_f64().unwrap();
            let space = f["space"].as_str().unwrap();
            let data = if space == "raw" { &x } else { &xs };
            let m = LogisticRegression {
                c: cc,
                ..Default::default()
            }
            .fit(data, &y)
            .unwrap();
            assert!(m.converged, "{name} C={cc} {space}: not converged");
            let ours: Vec<f64> = m.coef.iter().copied().chain([m.intercept]).collect();
            for (key_c, key_i, worst, tol) in [
                ("coef", "intercept", &mut worst_lbfgs, 1e-5),
                ("coef_newton", "intercept_newton", &mut worst_newton, 1e-7),
            ] {
                let mut theirs = vec_f64(&f[key_c]);
                theirs.push(f[key_i].as_f64().unwrap());
                let norm = theirs.iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let e = ours
                    .iter()
                    .zip(&theirs)
                    .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
                    / norm;
                *worst = worst.max(e);
                assert!(
                    e < tol,
                    "{name} C={cc} {space}: {key_c} rel {e:.1e}\n ours {ours:?}\n sklearn {theirs:?}"
                );
            }
        }
        // The pipeline (standardise on the training rows, then fit) at C = 1.
        let fitted = Classifier::Logistic(LogisticRegression::default())
            .fit(&x, &y, 0)
            .unwrap();
        let proba = fitted.predict_proba(&x).unwrap();
        for (a, b) in proba.iter().zip(vec_f64(&c["pipeline_proba_c1"])) {
            worst_proba = worst_proba.max((a - b).abs());
            assert!((a - b).abs() < 1e-7, "{name}: pipeline proba {a} vs {b}");
        }
    }
    eprintln!(
        "logistic: worst relative coefficient error vs lbfgs {worst_lbfgs:.1e}, vs newton-cholesky \
         {worst_newton:.1e}; scaler {worst_scaler:.1e}; pipeline proba {worst_proba:.1e}"
    );
}

/// One tree with every feature tried at every node and no bootstrap is deterministic up to ties
/// between features that split a node's samples alike (sklearn breaks them by its random
/// feature order, we by ours): on the rows that all of sklearn's seeds agree on it must give
/// sklearn's `DecisionTreeClassifier` probabilities exactly, with as many nodes where the count
/// does not depend on the seed (the features are float32 values, which is what sklearn's trees
/// compute with).
#[test]
fn single_tree_matches_sklearn_decision_tree() {
    let (mut rows, mut counted) = (0, 0);
    for c in cases("tree") {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (matrix(&c["x"]), vec_bool(&c["y"]));
        let train = c["train"].as_u64().unwrap() as usize;
        for f in c["fits"].as_array().unwrap() {
            let tree = RandomForest {
                trees: 1,
                max_depth: f["max_depth"].as_u64().map(|d| d as usize),
                min_samples_leaf: f["min_samples_leaf"].as_u64().unwrap() as usize,
                max_features: Some(x[0].len()),
                bootstrap: false,
                seed: 5,
            };
            let m = tree.fit(&x[..train], &y[..train]).unwrap();
            let what = format!("{name} {tree:?}");
            if let Some(nodes) = f["node_count"].as_u64() {
                assert_eq!(m.node_counts()[0] as u64, nodes, "{what}: nodes");
                counted += 1;
            }
            let proba = m.predict_proba(&x).unwrap();
            let stable = vec_bool(&f["stable"]);
            for (i, (a, b)) in proba.iter().zip(vec_f64(&f["proba"])).enumerate() {
                if stable[i] {
                    rows += 1;
                    assert!((a - b).abs() < 1e-12, "{what}: row {i}: {a} vs sklearn {b}");
                }
            }
        }
    }
    assert!(
        rows > 1500 && counted >= 6,
        "{rows} rows, {counted} node counts"
    );
    eprintln!("tree: {rows} rows and {counted} node counts equal to sklearn's");
}

/// The folds of a forest golden: fold `f` tests the samples with `fold[i] == f`.
fn fixed_folds(fold: &[u64]) -> Vec<Fold> {
    let k = fold.iter().max().unwrap() + 1;
    (0..k)
        .map(|f| {
            let (test, train) = (0..fold.len()).partition(|&i| fold[i] == f);
            Fold { train, test }
        })
        .collect()
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    let var = v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64;
    (m, var.sqrt())
}

/// Our forest's out-of-fold AUC on the golden data sets (200 trees, sklearn's defaults, the
/// golden's folds) against sklearn's `RandomForestClassifier` over S = 20 seeds. Both forests
/// are random functions of their seeds on fixed data and folds, so if they are the same
/// algorithm their AUCs have one distribution, of spread σ across seeds (0.002–0.01 here). With
/// S sklearn seeds and R of ours, the difference of the means has standard deviation
/// σ √(1/S + 1/R); we allow 4 of those (σ the larger of the two spreads), plus 0.002 for the
/// part of the spread that S and R seeds estimate poorly. (With R = 20 of ours and 30 more
/// sklearn seeds the means agreed within 1.3 standard deviations on every data set.)
#[test]
fn forest_agrees_with_sklearn_out_of_fold() {
    const R: u64 = 4;
    let rf = RandomForest::default();
    for c in cases("forest") {
        let name = c["name"].as_str().unwrap();
        let (x, y) = (matrix(&c["x"]), vec_bool(&c["y"]));
        let fold: Vec<u64> = c["fold"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_u64().unwrap())
            .collect();
        let folds = fixed_folds(&fold);
        let ours: Vec<f64> = (0..R)
            .map(|seed| {
                let s = out_of_fold_scores(&x, &y, &folds, &Classifier::Forest(rf), seed).unwrap();
                roc_auc(&s, &y).unwrap()
            })
            .collect();
        let sk = vec_f64(&c["sklearn_forest_aucs"]);
        let ((m_ours, sd_ours), (m_sk, sd_sk)) = (mean_sd(&ours), mean_sd(&sk));
        let s = sk.len() as f64;
        let tol = 4.0 * sd_ours.max(sd_sk) * (1.0 / s + 1.0 / R as f64).sqrt() + 0.002;
        eprintln!(
            "forest {name}: ours {m_ours:.4} (sd {sd_ours:.4}, {R} seeds), sklearn {m_sk:.4} \
             (sd {sd_sk:.4}, {s} seeds), |diff| {:.4} <= tol {tol:.4}",
            (m_ours - m_sk).abs()
        );
        assert!(
            (m_ours - m_sk).abs() <= tol,
            "{name}: forest AUC {m_ours} vs sklearn {m_sk} (tol {tol})"
        );
        // Logistic regression through the same folds: deterministic, so it must match closely.
        let s = out_of_fold_scores(
            &x,
            &y,
            &folds,
            &Classifier::Logistic(LogisticRegression::default()),
            0,
        )
        .unwrap();
        let lr = roc_auc(&s, &y).unwrap();
        let lr_sk = c["sklearn_logistic_auc"].as_f64().unwrap();
        assert!(
            (lr - lr_sk).abs() < 1e-3,
            "{name}: logistic {lr} vs {lr_sk}"
        );
        match name {
            // XOR: the forest solves it, a linear model cannot.
            "xor" => assert!(m_ours > 0.95 && lr < 0.65, "{m_ours} {lr}"),
            // One distribution: near 0.5 (the AUC's null sd at 150/150 is 0.033).
            "null" => assert!((m_ours - 0.5).abs() < 0.1, "{m_ours}"),
            _ => {}
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// No group is ever in a fold's training and test sets at once, and every sample is tested
    /// exactly once (and trained on in every other fold).
    #[test]
    fn grouped_folds_never_split_a_group(
        n in 2usize..120,
        n_groups in 2u64..30,
        k in 2usize..9,
        seed in any::<u64>(),
        label_seed in any::<u64>(),
    ) {
        let mut rng = Pcg64Mcg::seed_from_u64(label_seed);
        use rand::Rng;
        let groups: Vec<u64> = (0..n).map(|_| rng.random_range(0..n_groups) * 7 + 3).collect();
        // Mostly one label per group, a few mixed ones.
        let labels: Vec<bool> = groups
            .iter()
            .map(|g| if rng.random_bool(0.1) { rng.random_bool(0.5) } else { g % 2 == 0 })
            .collect();
        let distinct = groups.iter().collect::<std::collections::BTreeSet<_>>().len();
        match grouped_folds(&labels, &groups, k, seed) {
            Err(TwoSampleError::InvalidParameter { name: "groups", .. }) => {
                prop_assert!(distinct < 2);
            }
            Err(e) => prop_assert!(false, "{e}"),
            Ok(folds) => {
                prop_assert!(folds.len() <= k.min(distinct) && folds.len() >= 2.min(distinct));
                let mut tested = vec![0usize; n];
                for f in &folds {
                    prop_assert!(!f.test.is_empty());
                    prop_assert_eq!(f.train.len() + f.test.len(), n);
                    let test_groups: std::collections::BTreeSet<u64> =
                        f.test.iter().map(|&i| groups[i]).collect();
                    for &i in &f.train {
                        prop_assert!(!test_groups.contains(&groups[i]), "group split");
                        prop_assert!(!f.test.contains(&i));
                    }
                    for &i in &f.test {
                        tested[i] += 1;
                    }
                }
                prop_assert!(tested.iter().all(|&t| t == 1), "{:?}", tested);
            }
        }
    }
}

fn normal(rng: &mut Pcg64Mcg) -> f64 {
    <StandardNormal as Distribution<f64>>::sample(&StandardNormal, rng)
}

/// `groups` groups of `per` samples with `d` features; each group has a random offset of sd
/// `group_sd` (dependent samples), class `true` for even groups shifted by `shift` in feature 0.
fn grouped_data(
    groups: u64,
    per: u64,
    d: usize,
    group_sd: f64,
    shift: f64,
    seed: u64,
) -> (Vec<Vec<f64>>, Vec<bool>, Vec<u64>) {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let (mut x, mut y, mut g) = (vec![], vec![], vec![]);
    for gi in 0..groups {
        let offset: Vec<f64> = (0..d).map(|_| group_sd * normal(&mut rng)).collect();
        let label = gi % 2 == 0;
        for _ in 0..per {
            let mut row: Vec<f64> = offset.iter().map(|o| o + normal(&mut rng)).collect();
            if label {
                row[0] += shift;
            }
            x.push(row);
            y.push(label);
            g.push(gi);
        }
    }
    (x, y, g)
}

#[test]
fn classifier_test_does_not_depend_on_the_thread_count() {
    let (x, y, g) = grouped_data(16, 5, 4, 0.5, 0.8, 1);
    let options = ClassifierTestOptions {
        k: 4,
        repeats: 2,
        permutations: 9,
        seed: 42,
        pooling: AucPooling::WithinFold,
    };
    for classifier in [
        Classifier::Forest(RandomForest {
            trees: 15,
            seed: 3,
            ..Default::default()
        }),
        Classifier::Logistic(LogisticRegression::default()),
    ] {
        let run = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| classifier_test_with(&x, &y, &g, &classifier, &options).unwrap())
        };
        let (one, two) = (run(1), run(2));
        assert_eq!(one, two, "{classifier:?}");
        assert_eq!(one.repeat_aucs.len(), 2);
        assert_eq!(one.null_aucs.len(), 9);
        assert_eq!(one.folds, 4);
        // Another seed gives other folds and permutations.
        let other = classifier_test_with(
            &x,
            &y,
            &g,
            &classifier,
            &ClassifierTestOptions {
                seed: 43,
                ..options
            },
        )
        .unwrap();
        assert_ne!(one.null_aucs, other.null_aucs);
    }
}

#[test]
fn classifier_test_separates_distinct_samples_and_not_identical_ones() {
    let lr = Classifier::Logistic(LogisticRegression::default());
    let options = ClassifierTestOptions {
        k: 5,
        repeats: 2,
        permutations: 39,
        seed: 7,
        pooling: AucPooling::WithinFold,
    };
    // Well separated: AUC near 1, the smallest p-value 1/40.
    let (x, y, g) = grouped_data(20, 4, 3, 0.3, 4.0, 2);
    let t = classifier_test_with(&x, &y, &g, &lr, &options).unwrap();
    assert!(t.auc > 0.97, "{t:?}");
    assert_eq!(t.p_value, 1.0 / 40.0);
    assert_eq!(t.mixed_groups, 0);
    // Strongly dependent groups, no class difference: grouped folds and group permutations
    // keep the test honest (a split group would let the classifier recognise it).
    let (x, y, g) = grouped_data(20, 4, 3, 3.0, 0.0, 3);
    let forest = Classifier::Forest(RandomForest {
        trees: 30,
        ..Default::default()
    });
    let t = classifier_test_with(&x, &y, &g, &forest, &options).unwrap();
    // Not significant at 5 % (this null set's AUC within folds is 0.64, p 0.1: the 90th
    // percentile of its own permutations, whose mean is 0.49; pooled it was lower).
    assert!(t.auc < 0.7 && t.p_value > 0.05, "{t:?}");
    // The same data with every sample its own group: the folds split the real groups, the
    // forest recognises them, and the test (wrongly) finds a difference.
    let own: Vec<u64> = (0..x.len() as u64).collect();
    let naive = classifier_test_with(&x, &y, &own, &forest, &options).unwrap();
    assert!(naive.auc > 0.75 && naive.p_value < 0.05, "{naive:?}");
}

#[test]
fn classifier_test_reports_mixed_groups_and_refuses_bad_input() {
    let (x, mut y, g) = grouped_data(12, 4, 2, 0.2, 1.0, 4);
    let lr = Classifier::Logistic(LogisticRegression::default());
    let options = ClassifierTestOptions {
        k: 3,
        repeats: 1,
        permutations: 5,
        seed: 1,
        pooling: AucPooling::WithinFold,
    };
    y[1] = !y[1]; // group 0 now holds both labels
    let t = classifier_test_with(&x, &y, &g, &lr, &options).unwrap();
    assert_eq!(t.mixed_groups, 1);
    assert_eq!(
        classifier_test_with(&x, &y[1..], &g, &lr, &options),
        Err(TwoSampleError::LengthMismatch {
            what: "labels",
            got: x.len() - 1,
            expected: x.len()
        })
    );
    // One group of the positive class only.
    let y1: Vec<bool> = g.iter().map(|&gi| gi == 0).collect();
    assert_eq!(
        classifier_test_with(&x, &y1, &g, &lr, &options),
        Err(TwoSampleError::TooFewGroups {
            label: true,
            got: 1,
            needed: 2
        })
    );
    let mut bad = x.clone();
    bad[5][1] = f64::NAN;
    assert!(matches!(
        classifier_test_with(&bad, &y, &g, &lr, &options),
        Err(TwoSampleError::NonFiniteFeature { row: 5, col: 1, .. })
    ));
}

/// The mean AUC over 1000 null data sets (no class difference) of groups of the given sizes,
/// with a group offset of sd 0.7 in 8 features; even groups are `true`.
fn null_mean_auc(sizes: &[u64], k: usize, pooling: AucPooling) -> f64 {
    const REPS: u64 = 1000;
    let lr = Classifier::Logistic(LogisticRegression::default());
    let total: f64 = (0..REPS)
        .map(|seed| {
            let mut rng = Pcg64Mcg::seed_from_u64(5000 + seed);
            let (mut x, mut y, mut g) = (vec![], vec![], vec![]);
            for (gi, &n) in sizes.iter().enumerate() {
                let offset: Vec<f64> = (0..8).map(|_| 0.7 * normal(&mut rng)).collect();
                for _ in 0..n {
                    x.push(
                        offset
                            .iter()
                            .map(|o| o + normal(&mut rng))
                            .collect::<Vec<f64>>(),
                    );
                    y.push(gi % 2 == 0);
                    g.push(gi as u64);
                }
            }
            let options = ClassifierTestOptions {
                k,
                repeats: 1,
                permutations: 0,
                seed,
                pooling,
            };
            classifier_test_with(&x, &y, &g, &lr, &options).unwrap().auc
        })
        .sum();
    total / REPS as f64
}

/// With few groups and nothing to tell apart, pooling the folds' scores pulls the AUC below
/// 0.5: a fold's model leans away from the class of the groups it left out, the more so the
/// more the left-out groups' sizes differ, and the pooled AUC compares the scores of different
/// models. The pairs within a fold, scored by one model, do not (sklearn's figures:
/// `AucPooling`'s docs). 1000 null sets each: the means' standard error is about 0.007.
#[test]
fn within_fold_auc_is_unbiased_where_pooled_is_not() {
    // (group sizes, pooled's k, the most a pooled mean may be): 2 + 2 and 4 + 4 groups of 6,
    // 2 + 2 groups of unequal sizes (with k = 2 too, every fold holding one group of each
    // class), 4 + 4 of unequal sizes. Measured: pooled 0.234, 0.457, 0.104 (k 2: 0.240),
    // 0.402; within folds 0.510, 0.497, 0.492, 0.507.
    let cases: [(&[u64], usize, f64); 5] = [
        (&[6, 6, 6, 6], 5, 0.35),
        (&[6; 8], 5, 0.47),
        (&[2, 10, 10, 2], 5, 0.2),
        (&[2, 10, 10, 2], 2, 0.35),
        (&[2, 8, 4, 4, 6, 6, 8, 2], 5, 0.45),
    ];
    for (sizes, k, pooled_max) in cases {
        let pooled = null_mean_auc(sizes, k, AucPooling::Pooled);
        let within = null_mean_auc(sizes, 5, AucPooling::WithinFold);
        eprintln!("groups {sizes:?}: pooled (k {k}) {pooled:.3}, within folds {within:.3}");
        assert!(
            (within - 0.5).abs() < 0.03,
            "{sizes:?}: within folds {within}"
        );
        assert!(pooled < pooled_max, "{sizes:?}: pooled {pooled}");
    }
    // Where no test fold holds both classes, there is no pair: an error, not an AUC.
    let folds = [
        Fold {
            train: vec![2, 3],
            test: vec![0, 1],
        },
        Fold {
            train: vec![0, 1],
            test: vec![2, 3],
        },
    ];
    let err = within_fold_auc(&[0.1, 0.2, 0.3, 0.4], &[true, true, false, false], &folds);
    assert!(
        matches!(
            err,
            Err(TwoSampleError::InvalidParameter { name: "folds", .. })
        ),
        "{err:?}"
    );
    // One fold of 1 × 2 pairs (both right) and one of 1 × 1 (wrong): (2 + 0) / 3.
    let folds = [
        Fold {
            train: vec![3, 4],
            test: vec![0, 1, 2],
        },
        Fold {
            train: vec![0, 1, 2],
            test: vec![3, 4],
        },
    ];
    let labels = [true, false, false, true, false];
    let auc = within_fold_auc(&[0.9, 0.1, 0.2, 0.1, 0.8], &labels, &folds).unwrap();
    assert!((auc - 2.0 / 3.0).abs() < 1e-12, "{auc}");
    // Bad input is an error naming it, never a panic.
    assert!(matches!(
        within_fold_auc(&[0.9, 0.1], &labels, &folds),
        Err(TwoSampleError::LengthMismatch { what: "labels", .. })
    ));
    assert!(matches!(
        within_fold_auc(&[0.9, 0.1, 0.2, 0.1], &labels[..4], &folds),
        Err(TwoSampleError::InvalidParameter { name: "folds", .. })
    ));
}
