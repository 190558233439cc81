#!/usr/bin/env python3
"""Goldens for dgmn-droplet's Otsu threshold and Gaussian smoothing (run locally, not in CI).

Reference: scikit-image's `threshold_otsu` (256-bin histogram of the float image) and
`scipy.ndimage.gaussian_filter(..., mode="nearest", truncate=3.0)`.

    python3 -m venv /work/venvs/droplet && /work/venvs/droplet/bin/pip install numpy scikit-image pillow
    /work/venvs/droplet/bin/python tools/droplet_goldens.py [--photos ../shared/droplets]

Writes fixtures/droplet/otsu_goldens.json and the synthetic test images
fixtures/droplet/synthetic/*.npy (float32). The real photographs (x1-x9, GitHub
DropletDynamics/InkJetDroplet by Alireza Hashemi, EUPL-1.2) are read from --photos and never
copied; only thresholds computed on them are stored.
"""
import argparse
import json
import pathlib

import numpy as np
import scipy
import scipy.ndimage as ndi
import skimage
from PIL import Image
from skimage.filters import threshold_otsu

ROOT = pathlib.Path(__file__).resolve().parent.parent
SIGMA = 1.0
SAMPLE_PIXELS = [(0, 0), (10, 200), (57, 91), (115, 115), (120, 60), (229, 229), (200, 13)]


def synthetic_images():
    rng = np.random.default_rng(20261213)
    out = {}
    # Two well separated levels with noise.
    a = np.where(np.arange(64)[:, None] < 24, 0.15, 0.85) + np.zeros((64, 64))
    out["bimodal"] = a + rng.normal(0, 0.05, a.shape)
    # A droplet-like image: a small dark disc on a bright, uneven background, noise.
    y, x = np.mgrid[0:96, 0:96]
    bg = 0.8 + 0.15 * x / 95.0
    disc = (x - 40.3) ** 2 + (y - 52.7) ** 2 < 14.0 ** 2
    out["droplet"] = np.where(disc, 0.1, bg) + rng.normal(0, 0.02, bg.shape)
    # Three levels, unequal classes.
    lv = rng.choice([0.05, 0.4, 0.9], size=(50, 70), p=[0.1, 0.3, 0.6])
    out["three_levels"] = lv + rng.normal(0, 0.03, lv.shape)
    # A tiny value range (precision of the histogram edges).
    out["narrow_range"] = 0.5 + 1e-4 * rng.random((40, 40))
    return {k: v.astype(np.float32) for k, v in out.items()}


def case(name, kind, img):
    sm = ndi.gaussian_filter(img, SIGMA, mode="nearest", truncate=3.0)
    assert sm.dtype == np.float32
    h, w = img.shape
    samples = [[r, c, float(sm[r, c])] for r, c in SAMPLE_PIXELS if r < h and c < w]
    return {
        "name": name,
        "kind": kind,
        "shape": [h, w],
        "min": float(img.min()),
        "max": float(img.max()),
        "otsu_raw": float(threshold_otsu(img)),
        "otsu_smoothed": float(threshold_otsu(sm)),
        "smoothed_sum": float(sm.astype(np.float64).sum()),
        "smoothed_samples": samples,
    }


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--photos", default=str(ROOT.parent / "shared" / "droplets"))
    args = ap.parse_args()
    photos = pathlib.Path(args.photos)
    out_dir = ROOT / "fixtures" / "droplet"
    syn_dir = out_dir / "synthetic"
    syn_dir.mkdir(parents=True, exist_ok=True)
    cases = []
    for i in range(1, 10):
        arr = np.asarray(Image.open(photos / f"x{i}.png"))
        assert arr.dtype == np.uint8 and arr.ndim == 2, (arr.dtype, arr.shape)
        img = arr.astype(np.float32) / np.float32(255.0)
        cases.append(case(f"x{i}", "photo", img))
    for name, img in synthetic_images().items():
        np.save(syn_dir / f"{name}.npy", img)
        cases.append(case(name, "synthetic", img))
    doc = {
        "description": "Otsu thresholds (skimage.filters.threshold_otsu, 256 bins) of float32 "
        "images and of their Gaussian smoothing (scipy.ndimage.gaussian_filter, sigma 1, "
        "mode nearest, truncate 3). Photos: x1-x9 of ../shared/droplets (GitHub "
        "DropletDynamics/InkJetDroplet by Alireza Hashemi, EUPL-1.2), read as uint8 / 255; "
        "synthetic: fixtures/droplet/synthetic/<name>.npy.",
        "generator": "tools/droplet_goldens.py",
        "versions": {"numpy": np.__version__, "scipy": scipy.__version__,
                     "scikit-image": skimage.__version__},
        "sigma": SIGMA,
        "cases": cases,
    }
    path = out_dir / "otsu_goldens.json"
    path.write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {path} ({len(cases)} cases)")


if __name__ == "__main__":
    main()
