#!/usr/bin/env python3
"""Golden values for the dgmn-iqa metrics, computed with independent reference packages.

Writes
  fixtures/iqa/ssim_goldens.json   images (8-bit, hex) + SSIM from scikit-image and MS-SSIM from
                                   pytorch_msssim (where it applies) and from a NumPy port of
                                   TensorFlow's tf.image.ssim_multiscale formula
  fixtures/iqa/dists_goldens.json  DISTS from the DISTS_pytorch package, run in float64 with
                                   deterministic closed-form (non-pretrained) weights that the Rust
                                   test regenerates bit for bit (see closed_form_weights below)

Usage (needs numpy, scikit-image, torch, torchvision, pytorch_msssim, DISTS_pytorch; CI only
compares, it never runs this script):

    python tools/iqa_goldens.py [--only ssim|dists]
"""

import argparse
import json
import os
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
OUT = os.path.join(ROOT, "fixtures", "iqa")


# ----------------------------------------------------------------------------------- images
def droplet(rows, cols, cy, cx, radius, edge, noise, seed, bg=0.85, fg=0.15):
    """A backlit droplet: dark disc with a tanh edge of width `edge` and Gaussian noise."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:rows, 0:cols].astype(np.float64)
    d = np.hypot(y - cy, x - cx)
    img = fg + (bg - fg) * 0.5 * (1.0 + np.tanh((d - radius) / edge))
    img = img + noise * rng.standard_normal((rows, cols))
    return img


def texture(rows, cols, seed, smooth=2.0):
    from scipy.ndimage import gaussian_filter

    rng = np.random.default_rng(seed)
    t = gaussian_filter(rng.standard_normal((rows, cols)), smooth)
    t = (t - t.min()) / (t.max() - t.min())
    return t


def quantise(img):
    return np.clip(np.round(np.clip(img, 0, 1) * 255.0), 0, 255).astype(np.uint8)


def pairs():
    """(name, a_u8, b_u8) image pairs."""
    out = []
    a = quantise(droplet(230, 230, 115, 115, 40, 1.5, 0.0, 1))
    out.append(("droplet230_blur_noise", a, quantise(droplet(230, 230, 115, 115, 40, 4.0, 0.02, 2))))
    out.append(("droplet230_shift", a, quantise(droplet(230, 230, 118, 112, 40, 1.5, 0.0, 3))))
    out.append(("droplet230_identical", a, a.copy()))
    t = quantise(texture(64, 64, 4))
    out.append(("texture64_noise", t, quantise(t / 255.0 + 0.05 * np.random.default_rng(5).standard_normal((64, 64)))))
    g = np.add.outer(np.linspace(0, 1, 64), np.linspace(0, 0.5, 64)) / 1.5
    out.append(("gradient64_contrast", quantise(g), quantise(0.5 + 0.6 * (g - 0.5))))
    out.append(("droplet192x208_blur", quantise(droplet(192, 208, 90, 100, 30, 1.0, 0.01, 6)),
                quantise(droplet(192, 208, 90, 100, 31, 3.0, 0.01, 7))))
    out.append(("odd37x53", quantise(texture(37, 53, 8, 1.0)), quantise(texture(37, 53, 9, 1.0))))
    out.append(("droplet161x175", quantise(droplet(161, 175, 80, 85, 25, 2.0, 0.01, 10)),
                quantise(droplet(161, 175, 82, 84, 24, 2.5, 0.02, 11))))
    return out


def to_float(u8):
    return u8.astype(np.float64) / 255.0


def hexify(u8):
    return u8.tobytes().hex()


# ----------------------------------------------------------------------------------- MS-SSIM
WEIGHTS = np.array([0.0448, 0.2856, 0.3001, 0.2363, 0.1333])


def _gauss11():
    x = np.arange(11) - 5.0
    g = np.exp(-(x**2) / (2 * 1.5**2))
    return g / g.sum()


def _valid_filter(img, g):
    from scipy.signal import convolve2d

    k = np.outer(g, g)
    return convolve2d(img, k[::-1, ::-1], mode="valid")


def _ssim_cs_valid(x, y):
    g = _gauss11()
    c1, c2 = 0.01**2, 0.03**2
    mx, my = _valid_filter(x, g), _valid_filter(y, g)
    vx = _valid_filter(x * x, g) - mx * mx
    vy = _valid_filter(y * y, g) - my * my
    vxy = _valid_filter(x * y, g) - mx * my
    cs = (2 * vxy + c2) / (vx + vy + c2)
    l = (2 * mx * my + c1) / (mx * mx + my * my + c1)
    return float((l * cs).mean()), float(cs.mean())


def _tf_downsample(x):
    """tf.image.ssim_multiscale: pad odd sides by SYMMETRIC padding of the remainder at the end
    (= repeat the last row/col), then 2x2 average pooling, VALID."""
    r, c = x.shape
    x = np.pad(x, ((0, r % 2), (0, c % 2)), mode="symmetric")
    return 0.25 * (x[0::2, 0::2] + x[1::2, 0::2] + x[0::2, 1::2] + x[1::2, 1::2])


def n_scales(rows, cols):
    s, n = min(rows, cols), 0
    while n < 5 and s >= 11:
        n += 1
        s = (s + 1) // 2
    return n


def ms_ssim_tf_numpy(x, y):
    """MS-SSIM, TensorFlow's formula ported to NumPy, with dgmn-iqa's small-image rule (as many
    scales as keep the smaller side >= 11, exponents rescaled to the same total as the five)."""
    n = n_scales(*x.shape)
    # Five scales: the published exponents as they are; fewer: the first n rescaled so that they
    # sum to the same total as the five published ones (1.0001).
    w = WEIGHTS if n == 5 else WEIGHTS[:n] * (WEIGHTS.sum() / WEIGHTS[:n].sum())
    val = 1.0
    for k in range(n):
        s, cs = _ssim_cs_valid(x, y)
        term = cs if k < n - 1 else s
        val *= max(term, 0.0) ** w[k]
        if k < n - 1:
            x, y = _tf_downsample(x), _tf_downsample(y)
    return val


def ms_ssim_pytorch(x, y):
    import torch
    from pytorch_msssim import ms_ssim

    if min(x.shape) <= 160:
        return None
    # pytorch_msssim zero-pads odd sides before pooling; only sides that stay even until the last
    # downsampling are comparable with the TensorFlow convention.
    r, c = x.shape
    for _ in range(3):
        if r % 2 or c % 2:
            return None
        r, c = r // 2, c // 2
    if r % 2 or c % 2:
        return None
    tx = torch.from_numpy(x)[None, None]
    ty = torch.from_numpy(y)[None, None]
    # pytorch_msssim builds its window in float32; pass the same Gaussian in float64.
    win = torch.from_numpy(_gauss11()).view(1, 1, 1, 11)
    return float(ms_ssim(tx, ty, data_range=1.0, size_average=True, win=win))


def ssim_goldens():
    from skimage.metrics import structural_similarity

    cases = []
    for name, a, b in pairs():
        x, y = to_float(a), to_float(b)
        s = structural_similarity(x, y, gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1.0)
        ms_np = ms_ssim_tf_numpy(x, y)
        ms_pt = ms_ssim_pytorch(x, y)
        if ms_pt is not None:
            assert abs(ms_pt - ms_np) < 1e-10, (name, ms_pt, ms_np)
        cases.append({
            "name": name,
            "rows": int(a.shape[0]),
            "cols": int(a.shape[1]),
            "a_hex": hexify(a),
            "b_hex": hexify(b),
            "ssim_skimage": float(s),
            "ms_ssim_tf_numpy": ms_np,
            "ms_ssim_pytorch_msssim": ms_pt,
            "ms_ssim_scales": n_scales(*a.shape),
        })
        print(f"{name:28s} ssim={s:.8f} ms-ssim={ms_np:.8f} pytorch_msssim={ms_pt}")
    import skimage
    import pytorch_msssim  # noqa: F401

    doc = {
        "about": "Images are 8-bit (value/255), row-major, hex. ssim_skimage: skimage.metrics.structural_similarity("
        "gaussian_weights=True, sigma=1.5, use_sample_covariance=False, data_range=1) on float64. "
        "ms_ssim_tf_numpy: tools/iqa_goldens.py's NumPy port of tf.image.ssim_multiscale (valid 11x11 Gaussian "
        "window, odd sides padded by repeating the last row/col before 2x2 pooling) with the small-image rule. "
        "ms_ssim_pytorch_msssim: pytorch_msssim.ms_ssim on float64 where it applies (smaller side > 160 and "
        "sides even through the four downsamplings), null elsewhere.",
        "versions": {"scikit-image": skimage.__version__, "numpy": np.__version__},
        "cases": cases,
    }
    with open(os.path.join(OUT, "ssim_goldens.json"), "w") as f:
        json.dump(doc, f, indent=1)


# ----------------------------------------------------------------------------------- DISTS
VGG_CONVS = [  # (features index, in, out)
    (0, 3, 64), (2, 64, 64),
    (5, 64, 128), (7, 128, 128),
    (10, 128, 256), (12, 256, 256), (14, 256, 256),
    (17, 256, 512), (19, 512, 512), (21, 512, 512),
    (24, 512, 512), (26, 512, 512), (28, 512, 512),
]


def hash_uniform(n, salt):
    """n values in [-0.5, 0.5): u = ((i + salt) * 2654435761 mod 2^32) / 2^32 - 0.5, exact in
    float64 (the Rust test computes the same integers)."""
    i = np.arange(n, dtype=np.uint64) + np.uint64(salt)
    h = (i * np.uint64(2654435761)) % np.uint64(2**32)
    # A second mixing round so consecutive weights are not an arithmetic progression mod 1.
    h = (h ^ (h >> np.uint64(15))) * np.uint64(2246822519) % np.uint64(2**32)
    return h.astype(np.float64) / 2.0**32 - 0.5


def closed_form_weights():
    """Deterministic DISTS weights: conv weight = f32(u * sqrt(24 / fan_in)) (He-like variance),
    bias = f32(0.02 * u), alpha/beta = f32(0.1 + 0.05 * u), u from hash_uniform with a salt per
    tensor (conv k: 1000003 * (2k + 1) for weights, 1000003 * (2k + 2) for biases; alpha 77777,
    beta 88888)."""
    w = {}
    for k, (idx, cin, cout) in enumerate(VGG_CONVS):
        fan_in = cin * 9
        u = hash_uniform(cout * cin * 9, 1000003 * (2 * k + 1))
        w[f"features.{idx}.weight"] = (u * np.sqrt(24.0 / fan_in)).astype(np.float32).reshape(cout, cin, 3, 3)
        w[f"features.{idx}.bias"] = (0.02 * hash_uniform(cout, 1000003 * (2 * k + 2))).astype(np.float32)
    w["alpha"] = (0.1 + 0.05 * hash_uniform(1475, 77777)).astype(np.float32)
    w["beta"] = (0.1 + 0.05 * hash_uniform(1475, 88888)).astype(np.float32)
    return w


def build_dists(weights):
    """DISTS_pytorch.DISTS with the given weights, without downloading anything."""
    import torch
    import torchvision
    from DISTS_pytorch import DISTS_pt

    real_vgg16 = torchvision.models.vgg16
    DISTS_pt.models.vgg16 = lambda *a, **k: real_vgg16(weights=None)
    try:
        model = DISTS_pt.DISTS(load_weights=False)
    finally:
        DISTS_pt.models.vgg16 = real_vgg16
    stages = [model.stage1, model.stage2, model.stage3, model.stage4, model.stage5]
    with torch.no_grad():
        for idx, _, _ in VGG_CONVS:
            conv = None
            for st in stages:
                if str(idx) in st._modules:
                    conv = st._modules[str(idx)]
            conv.weight.copy_(torch.from_numpy(weights[f"features.{idx}.weight"]))
            conv.bias.copy_(torch.from_numpy(weights[f"features.{idx}.bias"]))
        model.alpha.copy_(torch.from_numpy(weights["alpha"]).view(1, -1, 1, 1))
        model.beta.copy_(torch.from_numpy(weights["beta"]).view(1, -1, 1, 1))
    return model.eval()


def dists_goldens():
    import torch

    torch.set_num_threads(2)
    weights = closed_form_weights()
    model = build_dists(weights).double()
    cases = []
    for name, a, b in pairs():
        if name.startswith("odd37"):
            continue  # fine for DISTS too, but keep the file small
        x = torch.from_numpy(to_float(a))[None, None].repeat(1, 3, 1, 1)
        y = torch.from_numpy(to_float(b))[None, None].repeat(1, 3, 1, 1)
        with torch.no_grad():
            d = float(model(x, y))
        cases.append({"name": name, "dists_pytorch_f64": d})
        print(f"{name:28s} dists={d:.10f}")
    import torchvision
    import DISTS_pytorch  # noqa: F401

    doc = {
        "about": "DISTS_pytorch.DISTS forward (require_grad=False, batch_average=False, no resizing), float64, "
        "grayscale repeated to 3 channels, with tools/iqa_goldens.py's closed_form_weights(); images are those "
        "of ssim_goldens.json with the same names.",
        "versions": {"torch": torch.__version__, "torchvision": torchvision.__version__},
        "cases": cases,
    }
    with open(os.path.join(OUT, "dists_goldens.json"), "w") as f:
        json.dump(doc, f, indent=1)


def bench_torch(threads=2, reps=5):
    """Times DISTS_pytorch (random-shaped closed-form weights, float32, CPU) on one 230x230 pair:
    the full forward of both images (the reference's own `forward`) and one image's features."""
    import time

    import torch

    torch.set_num_threads(threads)
    model = build_dists(closed_form_weights())
    _, a, b = pairs()[0]
    x = torch.from_numpy(to_float(a).astype(np.float32))[None, None].repeat(1, 3, 1, 1)
    y = torch.from_numpy(to_float(b).astype(np.float32))[None, None].repeat(1, 3, 1, 1)
    with torch.no_grad():
        for _ in range(2):
            model(x, y)
        t = []
        for _ in range(reps):
            t0 = time.perf_counter()
            model(x, y)
            t.append(time.perf_counter() - t0)
        f = []
        for _ in range(reps):
            t0 = time.perf_counter()
            model.forward_once(y)
            f.append(time.perf_counter() - t0)
    print(f"torch {torch.__version__}, {threads} threads: DISTS pair forward median {np.median(t)*1e3:.1f} ms, "
          f"one-image features median {np.median(f)*1e3:.1f} ms (min {min(f)*1e3:.1f})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", choices=["ssim", "dists"])
    ap.add_argument("--bench-torch", action="store_true", help="time DISTS_pytorch on CPU and exit")
    args = ap.parse_args()
    if args.bench_torch:
        bench_torch()
        sys.exit(0)
    os.makedirs(OUT, exist_ok=True)
    if args.only in (None, "ssim"):
        ssim_goldens()
    if args.only in (None, "dists"):
        dists_goldens()
    sys.exit(0)
