"""Paired signed-rank p-values of the recovery study at equal budgets (the README's
"Which metric, which algorithm"): MISABO's noise-free render RMSE at its default budget
(`cargo xtask recovery`) against CMA-ES's and L-SHADE's at MISABO-equal budgets
(`cargo xtask recovery --config configs/recovery_equal_evals.toml --out results/recovery-equal`),
pairs = same fixture and run index, metric MS-SSIM.

    python tools/recovery_equal_pvalues.py results/droplets/recovery_raw.jsonl \
        results/recovery-equal/droplets/recovery_raw.jsonl

Needs scipy.
"""

import json
import sys

from scipy.stats import wilcoxon


def load(path, metric="ms-ssim"):
    out = {}
    for line in open(path):
        line = line.strip()
        if not line:
            continue
        r = json.loads(line)
        if r.get("metric") == metric:
            out[(r["algo"], r["fixture"], r["run"])] = r["render_rmse"]
    return out


default, equal = load(sys.argv[1]), load(sys.argv[2])
reference = {(f, k): v for (a, f, k), v in default.items() if a == "MISABO"}
for algo in ["CMA-ES", "L-SHADE"]:
    pairs = [(v, reference[(f, k)]) for (a, f, k), v in equal.items() if a == algo and (f, k) in reference]
    x, y = zip(*pairs)
    lower = sum(a < b for a, b in pairs)
    p = wilcoxon(x, y, method="approx").pvalue
    print(f"{algo}: {len(pairs)} pairs, lower RMSE than MISABO in {lower}, p = {p:.2f}")
