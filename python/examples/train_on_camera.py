"""Train a restoration network on your own camera, then check it on your real frames.

    dgmn camera --photos my_frames/train --out my_cam          # the camera model (once)
    python train_on_camera.py my_cam my_frames/test            # needs torch

Training pairs come from ``dgmn.synth.Pairs(camera=...)`` through a plain
``torch.utils.data.DataLoader``; the check uses ``dgmn.eval``'s measures, which need no clean
truth. The network is the small U-Net of ``sim2real/nets.py``; swap in your own.
"""

import os
import sys

import numpy as np
import torch
from torch.utils.data import DataLoader

import dgmn
from dgmn import eval as ev

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "sim2real"))
from nets import UNet, centred_origin, predict  # noqa: E402


class CameraPairs(torch.utils.data.Dataset):
    """(degraded, sharp, mask, weight) crops of the camera model's pairs."""

    def __init__(self, camera, count=2000, size=384, crop=96, seed=0, foreground=1 / 3):
        # 384 px: most pairs reach the nozzle, as the camera's frames do (256 px: about half)
        self.pairs = dgmn.synth.Pairs(camera=camera, count=count, size=size, seed=seed)
        self.crop, self.seed, self.foreground = crop, seed, foreground

    def __len__(self):
        return len(self.pairs)

    def __getitem__(self, i):
        degraded, sharp = self.pairs[i]  # float32, 1 x size x size; item i depends only on i
        mask = self.pairs.mask(i)[None].astype(np.float32)  # the scene's drop mask
        weight = (~self.pairs.dont_care(i))[None].astype(np.float32)  # 0 on the nozzle
        rng = np.random.default_rng([self.seed, i])
        y, x = rng.integers(0, sharp.shape[1] - self.crop + 1, 2)
        drop = np.flatnonzero(mask[0])
        if rng.random() < self.foreground and len(drop):  # a third of the crops on a drop
            y, x = centred_origin(int(drop[rng.integers(len(drop))]), sharp.shape[1:], self.crop)
        win = (slice(None), slice(y, y + self.crop), slice(x, x + self.crop))
        return degraded[win], sharp[win], mask[win], weight[win]


def main(camera, test_frames, steps=600):
    torch.manual_seed(0)
    net = UNet()
    opt = torch.optim.Adam(net.parameters(), lr=2e-3)
    loader = DataLoader(CameraPairs(camera), batch_size=8, shuffle=True, num_workers=2)
    step = 0
    while step < steps:
        for d, s, m, w in loader:
            out = net(d)
            loss = torch.nn.functional.l1_loss(out[:, :1], s) + 0.1 * (
                torch.nn.functional.binary_cross_entropy_with_logits(out[:, 1:], m, weight=w)
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
            step += 1
            if step >= steps:
                break
    for name in dgmn.list_images(test_frames):
        frame = dgmn.read_image(os.path.join(test_frames, name))  # (H, W) gray float32
        truth = ev.segment(frame)  # the classic segmentation: truth on a sharp backlit camera
        clean, mask = predict(net, frame)
        seg = ev.mask_scores(mask, truth.mask, dont_care=truth.dont_care)
        den = ev.denoise_scores(frame, clean, drops=truth.mask, dont_care=truth.dont_care)
        print(
            f"{name}: IoU {seg['iou']:.3f}, diameter error {seg['diameter_err_px']:.1f} px, "
            f"noise left {den['noise_left']:.2f}, method-noise corr {den['method_noise_corr']:.3f}"
        )


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2])
