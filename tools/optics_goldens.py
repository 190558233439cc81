#!/usr/bin/env python3
"""Independent reference values for dgmn-optics (run locally, not in CI).

Writes fixtures/optics/goldens.json with
  * the Airy intensity [2 J1(v)/v]^2 from scipy.special.j1,
  * Airy kernels (point-sampled and 4x4-supersampled) built with NumPy,
  * the pixel-integrated Gaussian profile from scipy.special.ndtr,
  * edge-replicate convolutions from scipy.ndimage.convolve(mode="nearest"),
    including a kernel larger than the image.

Usage:  python3 -m venv /work/venvs/degrade && /work/venvs/degrade/bin/pip install numpy scipy
        /work/venvs/degrade/bin/python tools/optics_goldens.py
"""
import json
import os

import numpy as np
import scipy
from scipy import ndimage, special


def airy(v):
    v = np.asarray(v, dtype=np.float64)
    out = np.ones_like(v)
    nz = np.abs(v) > 1e-8
    out[nz] = (2.0 * special.j1(v[nz]) / v[nz]) ** 2
    return out


def airy_kernel(na, kd, ks, lam, s):
    h = kd // 2
    offs = (np.arange(s) + 0.5) / s - 0.5
    d = np.arange(-h, h + 1, dtype=np.float64)
    # sub-sample coordinates: pixel offset + sub offset
    x = (d[:, None] + offs[None, :]).reshape(-1)
    xx, yy = np.meshgrid(x, x)
    v = 2 * np.pi * na * ks / lam * np.sqrt(xx ** 2 + yy ** 2)
    f = airy(v).reshape(kd, s, kd, s).mean(axis=(1, 3))
    return f / f.sum()


def gauss_profile(n, sigma):
    h = n // 2
    x = np.arange(-h, h + 1, dtype=np.float64)
    p = special.ndtr((x + 0.5) / sigma) - special.ndtr((x - 0.5) / sigma)
    return p / p.sum()


def conv_case(rng, h, w, kr, kc):
    img = rng.random((h, w)).astype(np.float32)
    k = rng.random((kr, kc))
    k /= k.sum()
    out = ndimage.convolve(img.astype(np.float64), k, mode="nearest")
    return {
        "image": img.astype(np.float64).tolist(),
        "kernel": k.tolist(),
        "expected": out.tolist(),
    }


def main():
    rng = np.random.default_rng(20261213)
    v = np.linspace(0.0, 30.0, 121)
    data = {
        "generator": "tools/optics_goldens.py",
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "airy_profile": {"v": v.tolist(), "intensity": airy(v).tolist()},
        "airy_kernels": [
            {"na": 0.1, "kd": 15, "ks": 0.5, "wavelength_um": 0.55, "supersample": 1,
             "kernel": airy_kernel(0.1, 15, 0.5, 0.55, 1).tolist()},
            {"na": 0.151, "kd": 11, "ks": 1.0, "wavelength_um": 0.55, "supersample": 4,
             "kernel": airy_kernel(0.151, 11, 1.0, 0.55, 4).tolist()},
        ],
        "gaussian_profiles": [
            {"n": 11, "sigma": 1.3, "profile": gauss_profile(11, 1.3).tolist()},
            {"n": 31, "sigma": 0.6, "profile": gauss_profile(31, 0.6).tolist()},
        ],
        "convolutions": [
            conv_case(rng, 12, 10, 7, 5),
            conv_case(rng, 8, 9, 15, 13),
            conv_case(rng, 1, 6, 3, 9),
        ],
    }
    here = os.path.dirname(os.path.abspath(__file__))
    out = os.path.join(here, "..", "fixtures", "optics", "goldens.json")
    with open(out, "w") as f:
        json.dump(data, f)
    print("wrote", os.path.normpath(out))


if __name__ == "__main__":
    main()
