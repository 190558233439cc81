#!/usr/bin/env python3
"""Golden values for crates/dgmn-experiments/src/stats.rs, from SciPy.

Run in a throwaway venv (never needed by CI):

    python3 -m venv /work/venvs/xtask
    /work/venvs/xtask/bin/pip install numpy scipy
    /work/venvs/xtask/bin/python tools/stats_goldens.py

Writes fixtures/stats/ranksum.json, friedman.json, gamma.json and signedrank.json.
The signed-rank test is scipy.stats.wilcoxon(x, y, zero_method="wilcox", correction=False,
method="approx").
The rank-sum test is scipy.stats.mannwhitneyu(x, y, alternative="two-sided",
method="asymptotic", use_continuity=True) (tie-corrected variance,
continuity correction), which is what the Rust code implements.
"""
import json
import os

import numpy as np
import scipy
from scipy import special, stats

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "fixtures", "stats")


def ranksum_cases(rng):
    cases = []
    # Continuous samples, different sizes and locations.
    for n1, n2, shift in [(5, 5, 0.0), (10, 12, 0.5), (50, 50, 0.3), (50, 50, 2.0), (3, 8, -1.0), (20, 7, 0.0)]:
        x = rng.normal(0.0, 1.0, n1)
        y = rng.normal(shift, 1.0, n2)
        cases.append(("normal", x, y))
    # Heavy ties: small integers.
    for n1, n2 in [(10, 10), (50, 50), (7, 13)]:
        x = rng.integers(0, 4, n1).astype(float)
        y = rng.integers(1, 5, n2).astype(float)
        cases.append(("integer-ties", x, y))
    # Optimizer-like: many exact zeros against tiny positive values.
    x = np.zeros(50)
    y = np.concatenate([np.zeros(20), 10.0 ** rng.uniform(-300, -100, 30)])
    cases.append(("zeros-vs-tiny", x, y))
    x = np.concatenate([np.zeros(45), [1e-300, 2e-300, 3e-300, 1e-250, 5e-200]])
    y = np.full(50, 4.440892098500626e-16)
    cases.append(("near-zero-vs-constant", x, y))
    # Every value tied: SciPy's z is -inf and p clips to 1.
    cases.append(("all-zeros", np.zeros(50), np.zeros(50)))
    # Log-spread values (errors across orders of magnitude).
    x = 10.0 ** rng.uniform(-20, -5, 50)
    y = 10.0 ** rng.uniform(-18, -3, 50)
    cases.append(("log-spread", x, y))
    out = []
    for name, x, y in cases:
        with np.errstate(divide="ignore", invalid="ignore"):
            r = stats.mannwhitneyu(x, y, alternative="two-sided", method="asymptotic", use_continuity=True)
        out.append({"name": name, "x": x.tolist(), "y": y.tolist(), "u": float(r.statistic), "p": float(r.pvalue)})
    return out


def signedrank_cases(rng):
    cases = []
    for n, shift in [(10, 0.0), (27, 0.3), (45, 0.1), (90, -0.2), (90, 0.0)]:
        x = rng.normal(0.0, 1.0, n)
        y = x + rng.normal(shift, 0.5, n)
        cases.append(("normal", x, y))
    # Ties among |d| and zero differences (dropped).
    x = rng.integers(0, 5, 40).astype(float)
    y = rng.integers(0, 5, 40).astype(float)
    cases.append(("integer-ties-and-zeros", x, y))
    # Droplet-score-like: tiny paired differences.
    x = 0.117 + rng.normal(0, 5e-4, 90)
    y = x + rng.normal(5e-6, 2e-5, 90)
    cases.append(("tiny-differences", x, y))
    out = []
    for name, x, y in cases:
        r = stats.wilcoxon(x, y, zero_method="wilcox", correction=False, method="approx")
        out.append({"name": name, "x": x.tolist(), "y": y.tolist(),
                    "statistic": float(r.statistic), "p": float(r.pvalue)})
    return out


def friedman_cases(rng):
    cases = []
    # Continuous: 8 blocks x 4 treatments, and 10 x 6.
    cases.append(("continuous-8x4", rng.normal(0, 1, (8, 4)) + np.array([0.0, 0.3, 1.0, 0.1])))
    cases.append(("continuous-10x6", rng.normal(0, 1, (10, 6))))
    # Ties inside blocks (several algorithms reach 0).
    d = np.array([
        [0.0, 0.0, 4.36, 0.0],
        [0.0, 1e-113, 7.9e-3, 1.5e-19],
        [0.0, 2e-30, 5.5e3, 5e-16],
        [0.0, 9e-78, 0.26, 2e-10],
        [0.0, 0.0, 30.9, 0.0],
        [4.4e-16, 4e-15, 0.12, 5.9e-10],
        [0.0, 0.0, 0.78, 0.0],
        [7e-4, 0.17, 13.6, 0.36],
    ])
    cases.append(("paper-like-ties", d))
    cases.append(("integer-ties-12x3", rng.integers(0, 3, (12, 3)).astype(float)))
    out = []
    for name, d in cases:
        r = stats.friedmanchisquare(*[d[:, j] for j in range(d.shape[1])])
        ranks = np.array([stats.rankdata(row) for row in d])
        out.append({
            "name": name,
            "data": d.tolist(),
            "mean_ranks": ranks.mean(axis=0).tolist(),
            "statistic": float(r.statistic),
            "p": float(r.pvalue),
        })
    return out


def gamma_cases():
    out = []
    for a in [0.5, 1.0, 1.5, 2.5, 3.0, 10.0, 50.5]:
        for x in [1e-3, 0.5, 1.0, 2.9, 7.0, 20.0, 80.0]:
            out.append({"a": a, "x": x, "q": float(special.gammaincc(a, x))})
    return out


def main():
    rng = np.random.default_rng(20250613)
    os.makedirs(OUT, exist_ok=True)
    meta = {"generator": "tools/stats_goldens.py", "scipy": scipy.__version__, "numpy": np.__version__}
    for name, cases in [("ranksum", ranksum_cases(rng)), ("friedman", friedman_cases(rng)), ("gamma", gamma_cases()),
                        ("signedrank", signedrank_cases(np.random.default_rng(20261215)))]:
        with open(os.path.join(OUT, name + ".json"), "w") as f:
            json.dump({"meta": meta, "cases": cases}, f, indent=1)
            f.write("\n")
    print("wrote", OUT)


if __name__ == "__main__":
    main()
