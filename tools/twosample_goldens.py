#!/usr/bin/env python3
"""Goldens for crates/dgmn-measure/src/twosample (tests: crates/dgmn-measure/tests/twosample.rs).

Run with any Python that has numpy, scipy and scikit-learn (never needed by CI):

    /work/venv/bin/python tools/twosample_goldens.py

Writes fixtures/measure/twosample_goldens.json. It was run with (as the script prints, and
records in the file's "generator" field): Python 3.11, numpy 2.4.6, scipy 1.17.1,
scikit-learn 1.9.1.

* "ks": scipy.stats.ks_2samp(a, b) (two-sided, method='auto'): small and unequal sizes, heavy
  ties, very unequal sizes, the exact method up to 10000 values and the asymptotic one above,
  and equal sizes with a small D, where SciPy's exact series rounds above 1 and it falls back
  to the asymptotic p-value ("method" records which SciPy used).
  Large samples are not stored: they are u_i = ((i * mult + add) mod 2^32) / 2^32 (i = 0..n-1)
  mapped by v = u * scale + shift, exact in both languages.
* "auc": sklearn.metrics.roc_auc_score(labels, scores), with ties.
* "logistic": LogisticRegression(C=c) (l1_ratio=0, i.e. L2, fit_intercept=True) with the lbfgs
  solver at tol=1e-12 ("coef", "intercept") and with the newton-cholesky solver at the same tol
  ("coef_newton", "intercept_newton"), on raw features and on StandardScaler output (the
  scaler's mean_ and scale_ are recorded); "newton_gap" is the largest difference between the
  two solvers, a measure of how well the goldens themselves are converged. Feature values are
  rounded to 6 decimals before fitting (a shorter file).
* "forest": RandomForestClassifier(n_estimators=200) cross-validated out of fold on fixed folds
  (fold = i mod 5) for twenty random_state values: the pooled AUC of each, on two Gaussian blobs,
  an XOR problem (with the AUC of logistic regression, which cannot solve it) and two classes
  of one distribution.
* "tree": DecisionTreeClassifier (every feature at every node) on float32-exact features, for
  several max_depth / min_samples_leaf: its probabilities on the training and held-out rows,
  and which rows all of 20 random_state values agree on (ties between features that split a
  node's samples alike are broken by sklearn's random feature order).
"""
import json
import os
import platform
import sys
import warnings

import numpy as np
import scipy
import sklearn
from scipy import stats
from sklearn.ensemble import RandomForestClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.metrics import roc_auc_score
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "measure",
                   "twosample_goldens.json")


def weyl(n, mult, add, scale, shift):
    i = np.arange(n, dtype=np.uint64)
    u = ((i * np.uint64(mult) + np.uint64(add)) % np.uint64(2 ** 32)).astype(np.float64) / 2.0 ** 32
    return u * scale + shift


def ks_cases(rng):
    cases = []

    def sample(v):
        """A stored sample, or the Weyl formula's parameters (then the values it makes)."""
        if isinstance(v, dict):
            return v, weyl(v["n"], v["mult"], v["add"], v["scale"], v["shift"])
        # Samples of 1000 values or more are stored to 4 decimals (which adds ties).
        v = np.round(v, 4) if len(v) >= 1000 else v
        return v.tolist(), v

    def add(name, a, b):
        (ja, a), (jb, b) = sample(a), sample(b)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            r = stats.ks_2samp(a, b)
        # SciPy switches to the asymptotic p-value above 10000 values, or (with a warning) when
        # the exact one rounds outside [0, 1].
        fell_back = any("Exact calculation unsuccessful" in str(x.message) for x in w)
        method = "asymp" if fell_back or max(len(a), len(b)) > 10000 else "exact"
        cases.append({"name": name, "a": ja, "b": jb, "statistic": float(r.statistic),
                      "p": float(r.pvalue), "method": method})

    for n1, n2, shift in [(10, 10, 0.0), (10, 10, 1.0), (50, 50, 0.3), (7, 13, 0.5),
                          (20, 37, 0.0), (100, 150, 0.2), (300, 200, 0.15), (333, 333, 0.1),
                          (1000, 1200, 0.05), (4000, 3999, 0.03)]:
        add(f"normal-{n1}-{n2}-{shift}", rng.normal(0, 1, n1), rng.normal(shift, 1, n2))
    # Ties: small integers, within and between samples.
    for n1, n2 in [(30, 40), (200, 150), (25, 25)]:
        add(f"integer-ties-{n1}-{n2}", rng.integers(0, 5, n1).astype(float),
            rng.integers(1, 6, n2).astype(float))
    add("all-tied", np.zeros(12), np.zeros(9))
    add("one-value-each", np.array([1.0]), np.array([2.0]))
    # Very unequal sizes.
    for n1, n2, shift in [(3, 500, 0.5), (1, 50, 0.0), (5, 2000, 1.0), (2, 3, 0.0)]:
        add(f"unequal-{n1}-{n2}-{shift}", rng.normal(shift, 1, n1), rng.normal(0, 1, n2))
    # The largest exact sizes, from the Weyl formula (below).
    add("unequal-9-10000", rng.uniform(0.2, 1.1, 9),
        {"n": 10000, "mult": 3266489917, "add": 5, "scale": 1.0, "shift": 0.0})
    add("exact-10000-9999", {"n": 10000, "mult": 668265263, "add": 1, "scale": 1.0, "shift": 0.0},
        {"n": 9999, "mult": 2246822519, "add": 9, "scale": 1.02, "shift": 0.0})
    # Equal sizes and a small D: the exact series rounds above 1 and SciPy falls back.
    for n in [5, 50, 333]:
        add(f"interleaved-{n}", np.arange(n) * 2.0, np.arange(n) * 2.0 + 1.0)
    add("equal-1000-same", rng.normal(0, 1, 1000), rng.normal(0, 1, 1000))
    add("equal-60-same", rng.normal(0, 1, 60), rng.normal(0, 1, 60))
    # Heavy-tailed, far apart.
    add("cauchy-far", rng.standard_cauchy(80), rng.standard_cauchy(60) + 5.0)
    # Asymptotic method (max size above 10000): samples from the Weyl formula.
    mul = [2654435761, 2246822519, 3266489917, 668265263]
    for (n1, n2, scale, shift, tag) in [
            (12000, 11000, 1.0, 0.01, "large-shift-small-d"),   # n D^2 small: Durbin / Pelz-Good
            (12000, 11000, 1.0, 0.03, "large-shift-mid-d"),     # n D^2 >= 2.2: 2 * Smirnov
            (12000, 11000, 1.0, 0.3, "large-far"),              # n D^2 >= 370: p = 0
            (15000, 60, 1.0, 0.1, "large-vs-60"),               # effective n <= 140
            (20000, 400, 1.05, 0.0, "large-vs-400"),
            (10001, 3, 1.0, 0.2, "large-vs-3"),
            (15000, 60, 1.0, 0.15, "large-vs-60-pomeranz"),     # n <= 140, 0.75 < n D^2 <= 4
            (15000, 60, 1.0, 0.4, "large-vs-60-smirnov"),       # n <= 140, n D^2 > 4
            (10001, 204, 1.0, 0.0, "large-vs-204-durbin"),      # n > 140, n D^1.5 <= 1.4
            (250000, 200000, 1.0, 0.003, "huge-pelz-good")]:     # n > 100000: Pelz-Good
        sa = {"n": n1, "mult": mul[0], "add": 12345, "scale": 1.0, "shift": 0.0}
        sb = {"n": n2, "mult": mul[1], "add": 777, "scale": scale, "shift": shift}
        add("asymptotic-" + tag, sa, sb)
    return cases


def auc_cases(rng):
    cases = []
    for n, kind in [(20, "continuous"), (200, "continuous"), (57, "rounded"), (300, "rounded"),
                    (40, "integers"), (10, "constant"), (1000, "rounded")]:
        labels = rng.random(n) < 0.4
        labels[0], labels[1] = True, False
        s = rng.normal(0, 1, n) + 0.8 * labels
        if kind == "rounded":
            s = np.round(s, 1)
        elif kind == "integers":
            s = np.floor(s + 1).clip(0, 3)
        elif kind == "constant":
            s = np.full(n, 0.25)
        cases.append({"name": f"{kind}-{n}", "scores": s.tolist(), "labels": labels.tolist(),
                      "auc": float(roc_auc_score(labels, s))})
    return cases


def lr_fit(x, y, c, solver):
    m = LogisticRegression(C=c, solver=solver, tol=1e-12, max_iter=100000).fit(x, y)
    return m.coef_[0], float(m.intercept_[0])


def logistic_cases(rng):
    cases = []
    # Correlated features of different scales, overlapping classes.
    n, d = 200, 5
    y = rng.random(n) < 0.45
    cov = np.eye(d) + 0.4
    x = rng.multivariate_normal(np.zeros(d), cov, n)
    x[y] += np.array([0.8, -0.5, 0.0, 0.3, 0.1])
    x *= np.array([1.0, 10.0, 0.1, 3.0, 1.0])
    x[:, 4] += 50.0
    cases.append(("correlated-200x5", x, y, [0.01, 0.1, 1.0, 10.0, 100.0]))
    # Wide: more features than samples (identified by the penalty alone), one constant feature.
    n, d = 60, 80
    y = rng.random(n) < 0.5
    x = rng.normal(0, 1, (n, d))
    x[y, :3] += 0.7
    x[:, 7] = 3.0
    cases.append(("wide-60x80-constant", x, y, [0.05, 1.0]))
    # Nearly separable.
    n, d = 80, 2
    y = np.arange(n) % 2 == 0
    x = rng.normal(0, 0.5, (n, d))
    x[y, 0] += 2.5
    cases.append(("nearly-separable-80x2", x, y, [1.0, 100.0]))
    out = []
    for name, x, y, cs in cases:
        x = np.round(x, 6)  # shorter file; the fits are of these values
        fits = []
        scaler = StandardScaler().fit(x)
        xs = scaler.transform(x)
        for c in cs:
            for space, xx in [("raw", x), ("standardized", xs)]:
                coef, icpt = lr_fit(xx, y, c, "lbfgs")
                coef2, icpt2 = lr_fit(xx, y, c, "newton-cholesky")
                gap = max(np.max(np.abs(coef - coef2)), abs(icpt - icpt2))
                fits.append({"c": c, "space": space, "coef": coef.tolist(), "intercept": icpt,
                             "coef_newton": coef2.tolist(), "intercept_newton": icpt2,
                             "newton_gap": float(gap)})
        # The pipeline's probabilities at C = 1 on the training rows (checks the helper).
        pipe = make_pipeline(StandardScaler(), LogisticRegression(C=1.0, tol=1e-12, max_iter=100000))
        proba = pipe.fit(x, y).predict_proba(x)[:, 1]
        out.append({"name": name, "x": x.tolist(), "y": y.tolist(),
                    "scaler_mean": scaler.mean_.tolist(), "scaler_scale": scaler.scale_.tolist(),
                    "fits": fits, "pipeline_proba_c1": proba.tolist()})
    return out


def forest_cases(rng):
    out = []
    n = 300
    datasets = []
    y = np.arange(n) % 2 == 0
    x = rng.normal(0, 1, (n, 5))
    x[y, 0] += 1.0
    x[y, 1] += 0.5
    datasets.append(("blobs", x, y))
    x = rng.uniform(-1, 1, (n, 5))
    y = x[:, 0] * x[:, 1] > 0
    datasets.append(("xor", x, y))
    x = rng.normal(0, 1, (n, 10))
    y = rng.random(n) < 0.5
    datasets.append(("null", x, y))
    for name, x, y in datasets:
        x = np.round(x, 6)
        fold = np.arange(len(y)) % 5
        aucs = []
        for seed in range(20):
            s = np.zeros(len(y))
            for f in range(5):
                tr, te = fold != f, fold == f
                m = RandomForestClassifier(n_estimators=200, random_state=seed).fit(x[tr], y[tr])
                s[te] = m.predict_proba(x[te])[:, 1]
            aucs.append(float(roc_auc_score(y, s)))
        s = np.zeros(len(y))
        for f in range(5):
            tr, te = fold != f, fold == f
            m = make_pipeline(StandardScaler(), LogisticRegression()).fit(x[tr], y[tr])
            s[te] = m.predict_proba(x[te])[:, 1]
        out.append({"name": name, "x": x.tolist(), "y": y.tolist(), "fold": fold.tolist(),
                    "sklearn_forest_aucs": aucs, "sklearn_logistic_auc": float(roc_auc_score(y, s))})
        print(f"forest {name}: sklearn AUC mean {np.mean(aucs):.4f} sd {np.std(aucs, ddof=1):.4f}"
              f", logistic {roc_auc_score(y, s):.4f}", file=sys.stderr)
    return out


def tree_cases(rng):
    """Single deterministic CART trees: DecisionTreeClassifier with every feature tried at every
    node (max_features=None), which our forest reproduces with trees=1, bootstrap=False and
    max_features=d. sklearn's trees work in float32, so the features are float32 values (exact
    in float64): the splits, thresholds and leaves are then the same, not just alike."""
    from sklearn.tree import DecisionTreeClassifier
    out = []
    n = 200
    x = rng.normal(0, 1, (n, 4))
    y = rng.random(n) < 1 / (1 + np.exp(-(1.5 * x[:, 0] - x[:, 1] + 0.5 * x[:, 2] * x[:, 3])))
    datasets = [("logit-200x4", x, y)]
    x = rng.uniform(-1, 1, (n, 3))
    y = (x[:, 0] * x[:, 1] > 0) ^ (rng.random(n) < 0.1)
    datasets.append(("noisy-xor-200x3", x, y))
    for name, x, y in datasets:
        x = x.astype(np.float32).astype(np.float64)
        train = np.arange(n) < 150
        fits = []
        for max_depth, min_leaf in [(None, 1), (3, 1), (None, 5), (5, 3)]:
            probas, counts = [], set()
            for seed in range(20):
                t = DecisionTreeClassifier(max_depth=max_depth, min_samples_leaf=min_leaf,
                                           random_state=seed).fit(x[train], y[train])
                probas.append(t.predict_proba(x)[:, 1])
                counts.add(int(t.tree_.node_count))
            # Features that split a node's samples identically tie; sklearn takes the first in
            # its random feature order, so rows that such a split sends apart depend on the
            # seed. "stable" marks the rows on which all 20 seeds agree.
            stable = np.all(np.array(probas) == probas[0], axis=0)
            t = DecisionTreeClassifier(max_depth=max_depth, min_samples_leaf=min_leaf,
                                       random_state=0).fit(x[train], y[train])
            fits.append({"max_depth": max_depth, "min_samples_leaf": min_leaf,
                         "node_count": int(t.tree_.node_count) if len(counts) == 1 else None,
                         "proba": probas[0].tolist(),
                         "stable": stable.tolist()})
            print(f"tree {name} depth {max_depth} leaf {min_leaf}: {int(t.tree_.node_count)} "
                  f"nodes, {int(np.sum(~stable))} rows depend on the seed "
                  f"({int(np.sum(~stable[train]))} of them training rows)", file=sys.stderr)
        out.append({"name": name, "x": x.tolist(), "y": y.tolist(), "train": 150, "fits": fits})
    return out


def main():
    versions = (f"Python {platform.python_version()}, numpy {np.__version__}, scipy "
                f"{scipy.__version__}, scikit-learn {sklearn.__version__}")
    print(versions, file=sys.stderr)
    rng = np.random.default_rng(20260517)
    doc = {
        "generator": "tools/twosample_goldens.py (" + versions + ")",
        "ks": ks_cases(rng),
        "auc": auc_cases(rng),
        "logistic": logistic_cases(rng),
        "forest": forest_cases(rng),
        "tree": tree_cases(rng),
    }
    os.makedirs(os.path.dirname(OUT), exist_ok=True)
    with open(OUT, "w") as f:
        json.dump(doc, f, separators=(",", ":"))
        f.write("\n")
    print(f"wrote {OUT} ({os.path.getsize(OUT)} bytes)", file=sys.stderr)


if __name__ == "__main__":
    main()
