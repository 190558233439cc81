#!/usr/bin/env python3
"""Golden reference for dgmn-optim's CMA-ES: pycma's evaluations to reach 1e-8.

Runs pycma (https://github.com/CMA-ES/pycma, its default settings: active CMA,
BoundTransform box handling) on sphere, ellipsoid (condition 1e6) and
Rosenbrock in D = 10, box [-5, 5]^10, initial mean uniform in the box,
sigma0 = 0.3 * range = 3, IPOP restarts (population doubled, new uniform mean)
until f < 1e-8 or 100000 evaluations. Reports per function the evaluations at
the end of the first generation whose best value is below 1e-8, over 21 seeds,
and their median.

Run in a throwaway venv, never in CI:
    python3 -m venv /work/venvs/peers && /work/venvs/peers/bin/pip install cma numpy
    /work/venvs/peers/bin/python tools/peers_pycma_reference.py > fixtures/peers/pycma_reference.json
"""

import json
import sys

import cma
import numpy as np

DIM = 10
LO, HI = -5.0, 5.0
TARGET = 1e-8
MAX_EVALS = 100_000
RUNS = 21


def sphere(x):
    return float(np.sum(np.asarray(x) ** 2))


def ellipsoid(x):
    x = np.asarray(x)
    n = len(x)
    return float(np.sum(10.0 ** (6.0 * np.arange(n) / (n - 1)) * x**2))


def rosenbrock(x):
    x = np.asarray(x)
    return float(np.sum(100.0 * (x[1:] - x[:-1] ** 2) ** 2 + (1.0 - x[:-1]) ** 2))


def evals_to_target(f, seed):
    rng = np.random.default_rng(seed)
    evals = 0
    popsize = 4 + int(3 * np.log(DIM))
    restart = 0
    while evals < MAX_EVALS:
        x0 = rng.uniform(LO, HI, DIM)
        opts = {
            "bounds": [LO, HI],
            "popsize": popsize,
            "seed": int(seed) * 1000 + restart + 1,
            "verbose": -9,
            "maxfevals": MAX_EVALS - evals,
        }
        es = cma.CMAEvolutionStrategy(x0, 0.3 * (HI - LO), opts)
        while not es.stop():
            xs = es.ask()
            fs = [f(x) for x in xs]
            es.tell(xs, fs)
            evals += len(xs)
            if min(fs) < TARGET:
                return evals
        popsize *= 2
        restart += 1
    return None


def main():
    out = {
        "description": "pycma evaluations to reach f < 1e-8, D=10, box [-5,5]^10, "
        "x0 uniform in the box, sigma0 = 3 (0.3 of the range), IPOP restarts; "
        "made by tools/peers_pycma_reference.py",
        "pycma_version": cma.__version__,
        "numpy_version": np.__version__,
        "dim": DIM,
        "lower": LO,
        "upper": HI,
        "target": TARGET,
        "max_evals": MAX_EVALS,
        "runs": RUNS,
        "functions": {},
    }
    for name, f in [("sphere", sphere), ("ellipsoid", ellipsoid), ("rosenbrock", rosenbrock)]:
        evals = [evals_to_target(f, s) for s in range(RUNS)]
        ok = sorted(e for e in evals if e is not None)
        out["functions"][name] = {
            "evals": evals,
            "successes": len(ok),
            "median": float(np.median([e if e is not None else MAX_EVALS for e in evals])),
        }
        print(name, out["functions"][name]["median"], file=sys.stderr)
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
