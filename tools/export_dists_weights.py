#!/usr/bin/env python3
"""Write the DISTS weights file that `dgmn metric --metric dists --dists-weights FILE` and
`dgmn fit --metric dists --dists-weights FILE` read.

The file (safetensors, all float32) holds
  features.{i}.weight  [out, in, 3, 3]   the 13 convolutions of torchvision's VGG16 `features`
  features.{i}.bias    [out]             (i = 0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28)
  alpha, beta          [1475]            DISTS_pytorch's weights.pt (flattened from [1, 1475, 1, 1])

Needs torch, torchvision and DISTS_pytorch (`pip install torch torchvision dists-pytorch`), and
network access once for torchvision to download VGG16 IMAGENET1K_V1 (about 528 MB, cached under
~/.cache/torch). The DISTS alpha/beta come with the DISTS_pytorch package (its weights.pt).

    python tools/export_dists_weights.py --out dists_vgg16.safetensors
    python tools/export_dists_weights.py --out dists_vgg16.safetensors --check a.png b.png

`--check A B` prints DISTS_pytorch's score of two images with the exported weights, to compare
with `dgmn metric --metric dists --dists-weights FILE A B`; the images are read as dgmn reads them
(tools/dgmn_gray.py: 16-bit samples / 65535, colour by Rec. 709 luma), not with PIL's
`convert('L')` (8 bits, Rec. 601). `--random-init` uses a randomly
initialised VGG16 instead of the pretrained one (to test this script without a download; the
result is not a perceptual metric).
"""

import argparse
import json
import os
import struct
import sys

VGG_CONV_INDICES = [0, 2, 5, 7, 10, 12, 14, 17, 19, 21, 24, 26, 28]


def find_dists_weights(explicit):
    if explicit:
        return explicit
    import DISTS_pytorch

    candidates = [
        os.path.join(os.path.dirname(DISTS_pytorch.__file__), "weights.pt"),
        os.path.join(sys.prefix, "weights.pt"),  # where DISTS_pt.py itself looks
    ]
    for c in candidates:
        if os.path.exists(c):
            return c
    sys.exit(f"DISTS weights.pt not found (looked in {candidates}); pass --dists-weights-pt PATH")


def load_legacy_pickle(torch, path):
    """DISTS_pytorch's weights.pt is a legacy pickle. Since PyTorch 2.6 `torch.load` defaults to
    `weights_only=True`, which refuses it; the file ships inside the installed package, so it is
    loaded with `weights_only=False` where the argument exists (PyTorch >= 1.13) and plainly
    before that."""
    import inspect

    kwargs = {"map_location": "cpu"}
    if "weights_only" in inspect.signature(torch.load).parameters:
        kwargs["weights_only"] = False
    ab = torch.load(path, **kwargs)
    for key in ("alpha", "beta"):
        if key not in ab:
            sys.exit(f"{path}: no {key!r} tensor (keys: {sorted(ab)}); is it DISTS_pytorch's weights.pt?")
    return ab


def write_safetensors(path, tensors):
    """Minimal safetensors writer (F32 only): 8-byte little-endian header length, JSON header,
    then the raw little-endian data in header order."""
    import numpy as np

    header, blobs, offset = {}, [], 0
    for name in sorted(tensors):
        arr = np.ascontiguousarray(tensors[name], dtype="<f4")
        data = arr.tobytes()
        header[name] = {"dtype": "F32", "shape": list(arr.shape), "data_offsets": [offset, offset + len(data)]}
        blobs.append(data)
        offset += len(data)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    tmp = path + ".tmp"
    with open(tmp, "wb") as f:
        f.write(struct.pack("<Q", len(h)))
        f.write(h)
        for b in blobs:
            f.write(b)
    os.replace(tmp, path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", required=True, help="output .safetensors file")
    ap.add_argument("--dists-weights-pt", help="DISTS_pytorch's weights.pt (default: the installed package's)")
    ap.add_argument("--random-init", action="store_true", help="random VGG16 instead of IMAGENET1K_V1 (testing only)")
    ap.add_argument("--check", nargs=2, metavar=("A", "B"), help="print DISTS_pytorch's score of two images")
    args = ap.parse_args()

    import torch
    import torchvision

    if args.random_init:
        torch.manual_seed(0)
        vgg = torchvision.models.vgg16(weights=None)
    else:
        vgg = torchvision.models.vgg16(weights=torchvision.models.VGG16_Weights.IMAGENET1K_V1)
    feats = vgg.features.state_dict()
    tensors = {}
    for i in VGG_CONV_INDICES:
        tensors[f"features.{i}.weight"] = feats[f"{i}.weight"].detach().float().numpy()
        tensors[f"features.{i}.bias"] = feats[f"{i}.bias"].detach().float().numpy()
    ab = load_legacy_pickle(torch, find_dists_weights(args.dists_weights_pt))
    tensors["alpha"] = ab["alpha"].detach().float().reshape(-1).numpy()
    tensors["beta"] = ab["beta"].detach().float().reshape(-1).numpy()
    assert tensors["alpha"].shape == (1475,) and tensors["beta"].shape == (1475,)
    write_safetensors(args.out, tensors)
    print(f"wrote {args.out} ({os.path.getsize(args.out) / 1e6:.1f} MB, {'random-init' if args.random_init else 'IMAGENET1K_V1'} VGG16)")

    if args.check:
        from DISTS_pytorch import DISTS_pt

        real_vgg16 = DISTS_pt.models.vgg16
        DISTS_pt.models.vgg16 = lambda *a, **k: vgg
        try:
            model = DISTS_pt.DISTS(load_weights=False).eval()
        finally:
            DISTS_pt.models.vgg16 = real_vgg16
        with torch.no_grad():
            model.alpha.copy_(torch.from_numpy(tensors["alpha"]).view(1, -1, 1, 1))
            model.beta.copy_(torch.from_numpy(tensors["beta"]).view(1, -1, 1, 1))

        sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
        from dgmn_gray import read_gray

        def load(p):
            # Gray exactly as dgmn reads it (16-bit / 65535, Rec. 709 luma for colour; see
            # tools/dgmn_gray.py), repeated to 3 channels as dgmn's DISTS does.
            g = read_gray(p)
            return torch.from_numpy(g)[None, None].repeat(1, 3, 1, 1)

        with torch.no_grad():
            print(f"DISTS_pytorch: {float(model(load(args.check[0]), load(args.check[1]))):.6f}")


if __name__ == "__main__":
    main()
