"""Where the noise set's `nlf_b` tell comes from (README, "The AUC within folds").

Runs `dgmn.estimate_noise` (the estimator of `compare --dataset`'s noise set, default options)
on 230² crops about the main drop of each frame of two folders (six shifts per frame) and on
camera samples (`dgmn.synth.Pairs(camera=CAM)`), and prints each set's NLF slope and intercept
and the σ of its bins by intensity (the drop's dark interior is the first row).

    python tools/nlf_by_intensity.py TRAIN_FRAMES TEST_FRAMES CAMERA_DIR

Needs the `dgmn` package and pillow. It is a measurement, not a test.
"""

import glob
import os
import sys

import numpy as np
from PIL import Image

import dgmn
import dgmn.eval as ev

S = 230
SHIFTS = [(-20, -20), (0, 0), (20, 20), (-20, 20), (20, -20), (0, 25)]


def crops(folder):
    out = []
    files = sorted(f for f in glob.glob(os.path.join(folder, "*")) if f.lower().endswith((".jpg", ".jpeg", ".png", ".tif", ".tiff")))
    for f in files:
        im = np.asarray(Image.open(f).convert("L"), np.float32) / 255
        main = ev.main_component(ev.segment(im).mask)
        ys, xs = np.nonzero(main)
        cy, cx = int(ys.mean()), int(xs.mean())
        for dy, dx in SHIFTS:
            y0 = min(max(cy + dy - S // 2, 0), im.shape[0] - S)
            x0 = min(max(cx + dx - S // 2, 0), im.shape[1] - S)
            out.append(im[y0 : y0 + S, x0 : x0 + S])
    return out


def table(imgs, name):
    bins, ab = [], []
    for im in imgs:
        r = dgmn.estimate_noise(np.ascontiguousarray(im, np.float32))
        ab.append((r["a"], r["b"]))
        bins += [(b["intensity"], b["sigma"], b["count"]) for b in r["bins"]]
    ab, bins = np.array(ab), np.array(bins, float)
    print(f"{name}: a median {np.median(ab[:, 0]):.3g}, b median {np.median(ab[:, 1]):.3g}, "
          f"b > 0 in {int((ab[:, 1] > 0).sum())}/{len(ab)}")
    edges = [0, 0.08, 0.15, 0.25, 0.35, 0.45, 0.52, 0.58, 0.65, 1.0]
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (bins[:, 0] >= lo) & (bins[:, 0] < hi)
        if sel.any():
            w = bins[sel, 2]
            sigma = np.sqrt(np.average(bins[sel, 1] ** 2, weights=w))
            print(f"   I {lo:.2f}-{hi:.2f}: {int(sel.sum()):3d} bins, {int(w.sum()):7d} px, σ {sigma:.4f}")


def main(argv):
    if len(argv) != 3:
        raise SystemExit(__doc__)
    train, test, camera = argv
    photos_test, photos_train = crops(test), crops(train)
    ds = dgmn.synth.Pairs(camera=camera, count=len(photos_test), seed=5, size=S)
    samples = [np.round(np.clip(ds[i][0][0], 0, 1) * 255) / 255 for i in range(len(ds))]
    table(photos_train, "train photos")
    table(samples, "camera samples")
    table(photos_test, "test photos")


if __name__ == "__main__":
    main(sys.argv[1:])
