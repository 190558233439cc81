"""The sim-to-real study's training loop (python/examples/sim2real): two steps on four pairs.

Needs PyTorch, which CI does not install (the study's environment is made as the README's
"Does it help?" section says): without it these tests show as skipped, with the reason.
"""

import os
import sys

import numpy as np
import pytest

torch = pytest.importorskip(
    "torch", reason="PyTorch is not installed: the sim2real example's training loop needs it"
)

import dgmn  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples", "sim2real"))
import nets  # noqa: E402


def four_pairs():
    p = dgmn.Params(na=0.1, kd=21, ks=0.5, gk=21, gs=2.0, kv=40.0)
    return dgmn.synth.Pairs(params=p, count=4, size=64, seed=3)


def test_the_training_loop_runs_two_steps_on_four_pairs():
    bank = nets.PairBank.from_pairs(four_pairs())
    assert bank.degraded.shape == (4, 64, 64) and bank.mask.any()
    net = nets.UNet(width=8)
    before = [p.detach().clone() for p in net.parameters()]
    last = nets.train(net, bank, steps=2, batch=2, crop=32, seed=0)
    assert np.isfinite(last["loss"]) and last["loss"] > 0
    changed = sum(not torch.equal(a, b) for a, b in zip(before, net.parameters()))
    assert changed == len(before)
    clean, mask = nets.predict(net, bank.degraded[0][:60, :50])
    assert clean.shape == (60, 50) and mask.shape == (60, 50) and mask.dtype == bool


def test_training_is_determined_by_the_seed():
    bank = nets.PairBank.from_pairs(four_pairs())
    outs = []
    for _ in range(2):
        torch.manual_seed(5)
        net = nets.UNet(width=8)
        outs.append(nets.train(net, bank, steps=2, batch=2, crop=32, seed=5)["loss"])
    assert outs[0] == outs[1]


def test_the_default_unet_has_about_half_a_million_parameters():
    n = nets.parameter_count(nets.UNet())
    assert 400_000 < n < 600_000, n


def test_the_noise_free_target_is_the_blur_alone():
    pairs = four_pairs()
    bank = nets.PairBank.from_pairs(pairs, target="noise_free")
    assert np.array_equal(bank.sharp[1], pairs.noise_free(1)[0])
    assert not np.array_equal(bank.sharp[1], pairs[1][1][0])
    with pytest.raises(ValueError, match="target"):
        nets.PairBank.from_pairs(pairs, target="clean")


def test_dont_care_pixels_are_left_out_of_the_mask_loss():
    g = torch.Generator().manual_seed(0)
    out = torch.randn(2, 2, 16, 16, generator=g)
    sharp = torch.rand(2, 1, 16, 16, generator=g)
    m = (torch.rand(2, 1, 16, 16, generator=g) > 0.5).float()
    w = torch.ones_like(m)
    w[..., :8] = 0
    flipped = m.clone()
    flipped[..., :8] = 1 - flipped[..., :8]
    assert nets.loss_of(out, sharp, m, w)[0] == nets.loss_of(out, sharp, flipped, w)[0]
    assert nets.loss_of(out, sharp, m)[0] != nets.loss_of(out, sharp, flipped)[0]
    # Procedural pairs leave nothing out: the unweighted loss.
    bank = nets.PairBank.from_pairs(four_pairs())
    assert bank.dont_care is None
    assert next(bank.batches(2, 32, 0))[3] is None


def test_procedural_pairs_have_no_dont_care_pixels():
    pairs = four_pairs()
    dc = pairs.dont_care(0)
    assert dc.shape == (64, 64) and dc.dtype == bool and not dc.any()


def test_foreground_windows_are_centred_on_a_drop():
    # Four 96 px pairs, each with a 6 x 6 px drop at its own place: uniform 16 px windows
    # mostly miss it.
    img = np.full((4, 96, 96), 0.5, dtype=np.float32)
    mask = np.zeros((4, 96, 96), dtype=bool)
    for k, (y, x) in enumerate([(0, 0), (40, 70), (90, 90), (50, 10)]):
        mask[k, y : y + 6, x : x + 6] = True
    bank = nets.PairBank(img, img.copy(), mask)

    def share_with_drop(foreground):
        it = bank.batches(8, 16, 1, foreground)
        return np.mean([m.numpy().reshape(8, -1).any(1).mean() for _, _, m, _ in (next(it) for _ in range(25))])

    uniform, forced = share_with_drop(0.0), share_with_drop(1.0)
    assert uniform < 0.9, uniform
    assert forced == 1.0, forced  # every pair has a drop, so every window holds one
    # The default draws the uniform windows, seed for seed.
    a, b = next(bank.batches(4, 16, 7)), next(bank.batches(4, 16, 7, 0.0))
    assert all(torch.equal(x, y) for x, y in zip(a[:3], b[:3]))
    with pytest.raises(ValueError, match="foreground"):
        next(bank.batches(4, 16, 7, 1.5))


def test_collapsed_trainings_are_named_in_the_report():
    import study

    runs = [
        {"source": "camera", "seed": 0, "iou": v} for v in (0.9, 0.95, 0.97)
    ] + [{"source": "paper", "seed": 1, "iou": v} for v in (0.0, 0.02, 0.6)]
    assert study.collapsed_trainings(runs) == [("paper", 1, 0.02)]
    settings = {
        "parameters": 1, "steps": 150, "batch": 8, "crop": 96, "foreground": 1 / 3, "pairs": 128,
        "size": 384, "seeds": 1, "target": "sharp", "torch": "x", "threads": 2, "machine": "m",
        "wall_s": 60.0, "quick": True,
    }
    r = {"settings": settings, "runs": runs, "segmentation": {}, "denoising": {},
         "paired_tests_camera_minus": {}, "targets": {}, "truth": []}
    md = study.report_md(r, [])
    assert "paper seed 1 (0.020)" in md and "camera seed 0" not in md
    assert "checks the pipeline; it is not a result" in md
    settings["quick"] = False
    assert "not a result" not in study.report_md(r, [])
