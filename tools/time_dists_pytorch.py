#!/usr/bin/env python3
"""Time DISTS_pytorch's VGG16 feature forward (`forward_once`) on the CPU, for the side-by-side
comparison with `cargo bench -p bench-suite --bench iqa` (README, Performance).

    python tools/time_dists_pytorch.py [--size 230] [--threads 2] [--batch 16] [--reps 5]

Prints the median seconds of a single-image forward and, per image, of a `--batch`-image
forward. Timing does not depend on the weights' values, so VGG16 is randomly initialised (no
download): the numbers are speed only, not scores.
"""

import argparse
import json
import statistics
import time

import torch
import torchvision.models as models


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--size", type=int, default=230)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--reps", type=int, default=5)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    # DISTS_pt.DISTS() asks torchvision for the pretrained VGG16; give it a random one instead.
    orig = models.vgg16
    models.vgg16 = lambda *args, **kw: orig(weights=None)
    from DISTS_pytorch import DISTS

    try:
        model = DISTS(load_weights=False).eval()
    except TypeError:
        model = DISTS().eval()
    torch.manual_seed(0)

    def median_time(x, reps):
        with torch.no_grad():
            model.forward_once(x)  # warm-up
            ts = []
            for _ in range(reps):
                t = time.perf_counter()
                model.forward_once(x)
                ts.append(time.perf_counter() - t)
        return statistics.median(ts)

    one = torch.rand(1, 3, a.size, a.size)
    batch = torch.rand(a.batch, 3, a.size, a.size)
    t1 = median_time(one, a.reps)
    tb = median_time(batch, max(2, a.reps // 2))
    print(json.dumps({
        "torch": torch.__version__,
        "threads": a.threads,
        "size": a.size,
        "single_s": t1,
        "batch": a.batch,
        "batch_s": tb,
        "per_image_in_batch_s": tb / a.batch,
    }))


if __name__ == "__main__":
    main()
