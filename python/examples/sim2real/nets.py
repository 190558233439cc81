"""A small U-Net and its training loop, for (degraded, sharp) pairs of ``dgmn`` (PyTorch).

This file is an example, not part of the ``dgmn`` package: the package never imports torch.
The network predicts two maps from a degraded image: the clean image (channel 0) and the drop
mask's logit (channel 1), so one network and one budget serve both tasks of the sim-to-real
study (``study.py``).
"""

from __future__ import annotations

from typing import Any, Dict, Iterator, Optional, Sequence, Tuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

import dgmn


def _block(cin: int, cout: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Conv2d(cin, cout, 3, padding=1),
        nn.GroupNorm(min(8, cout), cout),
        nn.ReLU(inplace=True),
        nn.Conv2d(cout, cout, 3, padding=1),
        nn.GroupNorm(min(8, cout), cout),
        nn.ReLU(inplace=True),
    )


class UNet(nn.Module):
    """A 4-level U-Net (``width`` channels at the top, doubled per level; about 0.47 M
    parameters at ``width=16``). Input: ``N x 1 x H x W`` with H, W multiples of 8. Output:
    ``N x 2 x H x W``: the clean image (the input plus a predicted correction) and the mask
    logit."""

    def __init__(self, width: int = 16) -> None:
        super().__init__()
        w = width
        self.enc = nn.ModuleList([_block(1, w), _block(w, 2 * w), _block(2 * w, 4 * w)])
        self.mid = _block(4 * w, 8 * w)
        self.up = nn.ModuleList(
            [
                nn.ConvTranspose2d(8 * w, 4 * w, 2, stride=2),
                nn.ConvTranspose2d(4 * w, 2 * w, 2, stride=2),
                nn.ConvTranspose2d(2 * w, w, 2, stride=2),
            ]
        )
        self.dec = nn.ModuleList([_block(8 * w, 4 * w), _block(4 * w, 2 * w), _block(2 * w, w)])
        self.head = nn.Conv2d(w, 2, 1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        skips = []
        h = x
        for e in self.enc:
            h = e(h)
            skips.append(h)
            h = F.max_pool2d(h, 2)
        h = self.mid(h)
        for up, dec, s in zip(self.up, self.dec, reversed(skips)):
            h = dec(torch.cat([up(h), s], dim=1))
        out = self.head(h)
        return torch.cat([x + out[:, :1], out[:, 1:]], dim=1)


def parameter_count(net: nn.Module) -> int:
    """Trainable parameters."""
    return sum(p.numel() for p in net.parameters() if p.requires_grad)


def centred_origin(flat: int, shape: Tuple[int, int], crop: int) -> Tuple[int, int]:
    """The top-left corner of the ``crop`` x ``crop`` window centred on the pixel of flat index
    ``flat`` in an image of ``shape``, clipped to the image (the pixel stays inside)."""
    h, w = shape
    y, x = divmod(flat, w)
    return min(max(y - crop // 2, 0), h - crop), min(max(x - crop // 2, 0), w - crop)


class PairBank:
    """Training pairs held in memory: ``degraded``, ``sharp`` (float32 ``N x H x W``) and
    ``mask`` (bool), with seeded random crops. ``dont_care`` (bool, optional): pixels whose
    mask label is undefined (a camera scene's nozzle, :meth:`dgmn.synth.Pairs.dont_care`), left
    out of the mask's loss as the real frames' truth leaves the nozzle out."""

    def __init__(
        self, degraded: np.ndarray, sharp: np.ndarray, mask: np.ndarray, dont_care: Optional[np.ndarray] = None
    ) -> None:
        if not (degraded.shape == sharp.shape == mask.shape) or degraded.ndim != 3:
            raise ValueError(
                f"pairs must share an N x H x W shape: {degraded.shape}, {sharp.shape}, {mask.shape}"
            )
        if dont_care is not None and dont_care.shape != mask.shape:
            raise ValueError(f"dont_care is {dont_care.shape}, the pairs {mask.shape}")
        self.degraded, self.sharp, self.mask = degraded, sharp, mask
        # None when no pixel is left out: the loss is then the unweighted one, bit for bit.
        self.dont_care = dont_care if dont_care is not None and dont_care.any() else None

    @classmethod
    def from_pairs(
        cls, pairs: "dgmn.synth.Pairs", count: Optional[int] = None, target: str = "sharp"
    ) -> "PairBank":
        """The first ``count`` items of a :class:`dgmn.synth.Pairs` with their scene masks
        (:meth:`dgmn.synth.Pairs.mask`). ``target="sharp"``: restore the sharp image (denoise
        and deblur); ``"noise_free"``: the degraded image without its noise
        (:meth:`dgmn.synth.Pairs.noise_free`: denoise only)."""
        if target not in ("sharp", "noise_free"):
            raise ValueError(f"target={target!r}: expected 'sharp' or 'noise_free'")
        n = len(pairs) if count is None else count
        items = [pairs[i] for i in range(n)]
        d = np.stack([it[0][0] for it in items])
        if target == "sharp":
            s = np.stack([it[1][0] for it in items])
        else:
            s = np.stack([pairs.noise_free(i)[0] for i in range(n)])
        m = np.stack([pairs.mask(i) for i in range(n)])
        dc = np.stack([pairs.dont_care(i) for i in range(n)])
        return cls(d, s, m, dc)

    def __len__(self) -> int:
        return len(self.degraded)

    def batches(
        self, batch: int, crop: int, seed: int, foreground: float = 0.0
    ) -> Iterator[Tuple[Any, ...]]:
        """Endless seeded batches of random ``crop`` x ``crop`` windows: degraded, sharp, mask
        and the mask's weights (``None`` when the bank leaves no pixel out).

        ``foreground``: the share of windows centred on a drop pixel of their pair (drawn
        uniformly among the pair's drop pixels, the window clipped to the pair), as nnU-Net
        oversamples foreground patches (a third by default there); the others are uniform over
        the pair. 0 (the default) draws the same windows as before the option existed."""
        if not 0.0 <= foreground <= 1.0:
            raise ValueError(f"foreground={foreground}: expected a share in [0, 1]")
        rng = np.random.default_rng(seed)
        n, h, w = self.degraded.shape
        if crop > min(h, w):
            raise ValueError(f"crop {crop} is larger than the pairs ({h} x {w})")
        drops = [np.flatnonzero(m) for m in self.mask] if foreground > 0 else []
        while True:
            idx = rng.integers(0, n, batch)
            ys = rng.integers(0, h - crop + 1, batch)
            xs = rng.integers(0, w - crop + 1, batch)
            if foreground > 0:
                forced = rng.random(batch) < foreground
                picks = rng.random(batch)
                for k in np.flatnonzero(forced):
                    px = drops[idx[k]]
                    if len(px) == 0:
                        continue  # a pair without drop pixels keeps its uniform window
                    flat = int(px[min(int(picks[k] * len(px)), len(px) - 1)])
                    ys[k], xs[k] = centred_origin(flat, (h, w), crop)
            sl = [(i, slice(y, y + crop), slice(x, x + crop)) for i, y, x in zip(idx, ys, xs)]
            d = np.stack([self.degraded[i][a, b] for i, a, b in sl])[:, None]
            s = np.stack([self.sharp[i][a, b] for i, a, b in sl])[:, None]
            m = np.stack([self.mask[i][a, b] for i, a, b in sl])[:, None].astype(np.float32)
            wt = None
            if self.dont_care is not None:
                dc = np.stack([self.dont_care[i][a, b] for i, a, b in sl])[:, None]
                wt = torch.from_numpy((~dc).astype(np.float32))
            yield torch.from_numpy(d), torch.from_numpy(s), torch.from_numpy(m), wt


def loss_of(
    out: torch.Tensor, sharp: torch.Tensor, mask: torch.Tensor, weight: Optional[torch.Tensor] = None
) -> Tuple[torch.Tensor, Dict[str, float]]:
    """L1 on the clean image plus the mask's binary cross-entropy (weighted by ``weight``: 0
    where the label is undefined)."""
    l1 = F.l1_loss(out[:, :1], sharp)
    bce = F.binary_cross_entropy_with_logits(out[:, 1:], mask, weight=weight)
    return l1 + 0.1 * bce, {"l1": l1.item(), "bce": bce.item()}


def train(
    net: nn.Module,
    bank: PairBank,
    *,
    steps: int,
    batch: int = 8,
    crop: int = 128,
    lr: float = 2e-3,
    seed: int = 0,
    foreground: float = 0.0,
    log_every: int = 0,
    log=print,
) -> Dict[str, float]:
    """Train ``net`` for ``steps`` Adam steps (cosine-decayed learning rate) on seeded random
    crops of ``bank`` (``foreground``: the share centred on a drop, :meth:`PairBank.batches`);
    returns the last step's losses."""
    torch.manual_seed(seed)
    opt = torch.optim.Adam(net.parameters(), lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(1, steps))
    net.train()
    last: Dict[str, float] = {}
    for step, (d, s, m, wt) in zip(range(steps), bank.batches(batch, crop, seed, foreground)):
        opt.zero_grad(set_to_none=True)
        loss, parts = loss_of(net(d), s, m, wt)
        if not torch.isfinite(loss):
            raise FloatingPointError(f"the loss is not finite at step {step}: {parts}")
        loss.backward()
        opt.step()
        sched.step()
        last = {"loss": loss.item(), **parts}
        if log_every and (step + 1) % log_every == 0:
            log(f"  step {step + 1}/{steps}: loss {last['loss']:.4f} (l1 {parts['l1']:.4f}, bce {parts['bce']:.4f})")
    return last


@torch.no_grad()
def predict(
    net: nn.Module, image: np.ndarray, multiple: int = 8, margin: int = 32
) -> Tuple[np.ndarray, np.ndarray]:
    """The clean image and the drop mask (probability > 0.5) of one 2-D image. The image is
    mirrored by ``margin`` px on every side (the U-Net paper's overlap-tile border, so the
    network never sees the window's edge as an edge) and to a multiple of ``multiple``."""
    net.eval()
    h, w = image.shape
    m = min(margin, h - 1, w - 1)
    ph, pw = (-(h + 2 * m)) % multiple, (-(w + 2 * m)) % multiple
    x = torch.from_numpy(np.ascontiguousarray(image, dtype=np.float32))[None, None]
    x = F.pad(x, (m, m + pw, m, m + ph), mode="reflect")
    out = net(x)[0, :, m : m + h, m : m + w]
    return out[0].clamp(0, 1).numpy(), (out[1] > 0).numpy()
