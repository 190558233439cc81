"""The sim-to-real measures of ``dgmn.eval`` on synthetic images with known answers."""

import numpy as np
import pytest

import dgmn
from dgmn import eval as ev


def disc(shape, cx, cy, r):
    yy, xx = np.mgrid[0 : shape[0], 0 : shape[1]]
    return (xx - cx) ** 2 + (yy - cy) ** 2 <= r * r


def frame(shape=(200, 260), seed=0, noise=0.01):
    """A backlit frame: a drop with a bright spot, a satellite and a nozzle at the left edge."""
    rng = np.random.default_rng(seed)
    bg = 0.6 + 0.05 * np.linspace(-1, 1, shape[1])[None, :]
    t = np.ones(shape)
    drop = disc(shape, 150, 100, 40)
    t[drop] = 0.05
    t[disc(shape, 150, 100, 8)] = 1.2  # the spot: a hole of the dark outline
    sat = disc(shape, 225, 100, 6)
    t[sat] = 0.05
    t[80:120, :30] = 0.03  # the nozzle
    img = bg * t + noise * rng.standard_normal(shape)
    truth = drop | sat
    return np.clip(img, 0, 1).astype(np.float32), truth


def test_segment_finds_drops_fills_the_spot_and_sets_the_nozzle_aside():
    img, truth = frame()
    seg = ev.segment(img)
    # Within the edge pixels' rounding, the drop and satellite; the spot is filled.
    assert seg.mask[100, 150]
    assert ev.mask_scores(seg.mask, truth)["iou"] > 0.95
    assert seg.dont_care[100, 10] and not seg.mask[100, 10]
    assert seg.main is not None and abs(seg.main["cx"] - 150) < 1


def test_a_known_mask_gives_iou_one_and_no_errors():
    truth = disc((100, 120), 60, 50, 20)
    s = ev.mask_scores(truth.copy(), truth)
    assert s["iou"] == 1.0
    assert s["diameter_err_px"] == 0.0
    assert s["centroid_err_px"] == 0.0


def test_a_one_pixel_shift_gives_a_centroid_error_of_one():
    truth = disc((100, 120), 60, 50, 20)
    shifted = np.roll(truth, 1, axis=1)
    s = ev.mask_scores(shifted, truth)
    assert s["centroid_err_px"] == pytest.approx(1.0, abs=1e-9)
    assert s["diameter_err_px"] == pytest.approx(0.0, abs=1e-9)
    assert s["iou"] < 1.0
    # Down and right by one: sqrt(2).
    both = np.roll(np.roll(truth, 1, axis=0), 1, axis=1)
    assert ev.mask_scores(both, truth)["centroid_err_px"] == pytest.approx(np.sqrt(2), abs=1e-9)


def test_empty_prediction_and_dont_care():
    truth = disc((100, 120), 60, 50, 20)
    s = ev.mask_scores(np.zeros_like(truth), truth)
    assert s["iou"] == 0.0 and s["centroid_err_px"] is None
    assert s["diameter_err_px"] == pytest.approx(2 * np.sqrt(truth.sum() / np.pi))
    # A predicted nozzle inside don't-care costs nothing.
    pred = truth.copy()
    pred[:, :10] = True
    dc = np.zeros_like(truth)
    dc[:, :12] = True
    assert ev.mask_scores(pred, truth, dont_care=dc)["iou"] == 1.0
    assert ev.mask_scores(pred, truth)["iou"] < 1.0


def test_white_noise_residual_has_no_method_noise_correlation():
    img, truth = frame(noise=0.0)
    rng = np.random.default_rng(3)
    noisy = img + 0.02 * rng.standard_normal(img.shape).astype(np.float32)
    mn = ev.method_noise(noisy, img)  # the output is the clean image: residual = the noise
    assert abs(mn["corr"]) < 0.03, mn
    assert not mn["flagged"]


def test_a_smoothed_image_residual_is_flagged():
    img, truth = frame(noise=0.01)
    out = ev.gaussian_blur(img, 2.0)  # removes the noise and the edges
    mn = ev.method_noise(img, out)
    assert mn["corr"] > 0.3, mn
    assert mn["flagged"]


def test_noise_left_of_the_clean_image_is_small_and_of_the_input_one():
    clean, truth = frame(noise=0.0)
    rng = np.random.default_rng(5)
    noisy = (clean + 0.02 * rng.standard_normal(clean.shape)).astype(np.float32)
    seg = ev.segment(noisy)
    s = ev.denoise_scores(noisy, clean, drops=seg.mask, dont_care=seg.dont_care)
    assert s["noise_left"] < 0.05, s
    assert s["noise_sigma_in"] == pytest.approx(0.02, rel=0.1)
    same = ev.denoise_scores(noisy, noisy, drops=seg.mask, dont_care=seg.dont_care)
    assert same["noise_left"] == pytest.approx(1.0)
    assert same["method_noise_corr"] == 0.0
    assert same["diameter_change_px"] == 0.0
    # Half the noise left: noise_left 0.5.
    half = (clean + 0.5 * (noisy - clean)).astype(np.float32)
    h = ev.denoise_scores(noisy, half, drops=seg.mask, dont_care=seg.dont_care)
    assert h["noise_left"] == pytest.approx(0.5, rel=0.02)
    assert h["contrast_ratio"] == pytest.approx(1.0, abs=0.05)


def test_noise_sigma_sees_correlated_noise():
    rng = np.random.default_rng(7)
    n = rng.standard_normal((256, 256))
    smooth = ev.gaussian_blur(n, 1.5)
    flat = np.ones(n.shape, bool)
    s = ev.noise_sigma(0.5 + smooth, flat)
    # The blurred noise's σ (about 0.19 of the white σ for σ = 1.5) is measured, not lost.
    assert s == pytest.approx(float(smooth.std()), rel=0.15)


def test_bad_inputs_are_named():
    with pytest.raises(dgmn.DgmnError, match="2-D"):
        ev.segment(np.zeros(5))
    with pytest.raises(dgmn.DgmnError, match="NaN"):
        ev.segment(np.full((10, 10), np.nan))
    with pytest.raises(dgmn.DgmnError, match="level"):
        ev.segment(np.ones((10, 10)), level=1.5)
    with pytest.raises(dgmn.DgmnError, match="shape"):
        ev.mask_scores(np.zeros((3, 3), bool), np.zeros((4, 4), bool))


def test_label_mask_counts_components():
    m = np.zeros((10, 10), bool)
    m[1:3, 1:3] = True
    m[6:9, 6:9] = True
    labels, areas = dgmn.label_mask(m)
    assert sorted(areas) == [4, 9]
    assert labels[0, 0] == 0 and labels[1, 1] != labels[7, 7]


def test_edge_slope_falls_with_blur_and_rises_with_sharpening():
    img, truth = frame(noise=0.0)
    blurred = ev.gaussian_blur(img, 2.0)
    s0, s1 = ev.edge_slope(img, truth), ev.edge_slope(blurred, truth)
    assert s1 < 0.7 * s0
    seg = ev.segment(blurred)
    sc = ev.denoise_scores(blurred, img, drops=seg.mask, dont_care=seg.dont_care)
    assert sc["edge_sharpening"] > 1.3  # the "output" is sharper than its input
    same = ev.denoise_scores(blurred, blurred, drops=seg.mask, dont_care=seg.dont_care)
    assert same["edge_sharpening"] == pytest.approx(1.0)
