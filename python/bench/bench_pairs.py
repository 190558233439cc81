"""Pairs.__getitem__ against the Rust generator alone, side by side in one process.

    python python/bench/bench_pairs.py [--size 230] [--n 400] [--repeats 5]

Settings of bench-suite's `synth_typical` (kd = gk = 31, kv = 40, jitter 0.1).
The Rust peer (`_SynthCore._rust_seconds`) plans and generates the same
indices with one generator and no Python; `Pairs[i]` adds the Python call,
the index checks and the two numpy arrays. Prints per-item times (median of
the repeats, alternating the two) and their ratio. With --torch it also times
a torch DataLoader (batch 32, 2 workers) over the same dataset.
"""

import argparse
import statistics
import time

import dgmn
from dgmn.synth import Pairs

P = dgmn.Params(na=0.1, kd=31, ks=0.5, gk=31, gs=3.0, kv=40.0, theta=90.0)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=230)
    ap.add_argument("--n", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--torch", action="store_true")
    a = ap.parse_args()
    ds = Pairs(P, count=1_000_000, size=a.size, jitter=0.1, seed=1)
    core = ds._core()
    idx = list(range(1, a.n + 1))
    ds[0]
    core._rust_seconds([0])
    py_t, rs_t = [], []
    for _ in range(a.repeats):
        t0 = time.perf_counter()
        for i in idx:
            ds[i]
        py_t.append((time.perf_counter() - t0) / a.n)
        rs_t.append(core._rust_seconds(idx) / a.n)
    py, rs = statistics.median(py_t), statistics.median(rs_t)
    print(f"size {a.size}: Pairs[i] {py * 1e3:.3f} ms/item, Rust plan+generate {rs * 1e3:.3f} ms/item, "
          f"ratio {py / rs:.3f} (median of {a.repeats} x {a.n} items)")
    print("  all repeats Pairs:", " ".join(f"{t * 1e3:.3f}" for t in py_t))
    print("  all repeats Rust: ", " ".join(f"{t * 1e3:.3f}" for t in rs_t))
    if a.torch:
        import torch

        for workers in (0, 2):
            loader = torch.utils.data.DataLoader(
                Pairs(P, count=4096, size=a.size, jitter=0.1, seed=1),
                batch_size=32, shuffle=True, num_workers=workers,
            )
            t0 = time.perf_counter()
            n = 0
            for d, s in loader:
                n += d.shape[0]
            dt = time.perf_counter() - t0
            print(f"DataLoader, {workers} workers, batch 32: {n / dt:.0f} samples/s "
                  f"({n} samples in {dt:.2f} s, incl. worker start-up)")


if __name__ == "__main__":
    main()
