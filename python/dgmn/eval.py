"""Measures for checking a restoration or segmentation network on a camera's real frames.

Real photographs have no clean truth, so these measures need none (numpy only; no torch):

* :func:`segment` -- the classic segmentation used as the truth for drop masks: the frame's
  backlight by a grey-level closing, pixels darker than ``level`` (default half) of it, holes
  (the bright spot) filled, objects touching the frame's edge (the nozzle) set aside as
  "don't care". It is reliable on sharp backlit cameras; :func:`segment` at two other levels
  measures how much the truth itself depends on the threshold.
* :func:`mask_scores` -- IoU, equivalent-diameter error and centroid error of a predicted mask.
* :func:`denoise_scores` -- for a denoised output of a noisy frame: the background noise left
  (σ of the output over σ of the input in flat regions), the method noise of Buades et al.
  (2005) (the residual ``input - output`` must look like noise: its correlation with the
  image's gradient, and its noise level against the photograph's measured one), and the change
  of the drop (diameter and contrast of the output against the input).

Every function takes 2-D float arrays with values in [0, 1] (1 = bright backlight) and returns
plain Python numbers, so results go straight into JSON.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Dict, List, Optional

import numpy as np

from . import _dgmn

__all__ = [
    "DROP_KINDS",
    "METHOD_NOISE_FLAG",
    "Segmentation",
    "segment",
    "mask_scores",
    "main_component",
    "flat_region",
    "noise_sigma",
    "gradient_magnitude",
    "method_noise",
    "denoise_scores",
    "gaussian_blur",
    "edge_slope",
]

#: The object kinds of :func:`dgmn.analyze_frame` that are drops (ligaments and satellites too).
DROP_KINDS = ("main_drop", "drop", "ligament", "satellite")

#: A method-noise correlation above this is flagged as structure removed with the noise.
METHOD_NOISE_FLAG = 0.1


@dataclass
class Segmentation:
    """A frame's drop mask: see :func:`segment`."""

    #: Drop pixels (main drop, drops, ligaments, satellites; holes filled), bool (H, W).
    mask: np.ndarray
    #: Pixels that count neither way: edge objects (the nozzle) and faint dust, grown by a margin.
    dont_care: np.ndarray
    #: The objects of :func:`dgmn.analyze_frame` (dicts).
    objects: List[Dict[str, Any]] = field(default_factory=list)
    #: Label image of :func:`dgmn.analyze_frame` (object numbers).
    labels: Optional[np.ndarray] = None

    @property
    def main(self) -> Optional[Dict[str, Any]]:
        """The main drop's object dict, if any."""
        for o in self.objects:
            if o["kind"] == "main_drop":
                return o
        return None


def _as_image(a: Any, what: str) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim == 3 and a.shape[0] == 1:
        a = a[0]
    if a.ndim != 2 or a.size == 0:
        raise _dgmn.DgmnError(f"{what} must be a non-empty 2-D image, got shape {a.shape}")
    a = a.astype(np.float32, copy=False)
    if not np.isfinite(a).all():
        raise _dgmn.DgmnError(f"{what} holds NaN or infinite values")
    return a


def _as_mask(a: Any, what: str, shape: Optional[tuple] = None) -> np.ndarray:
    a = np.asarray(a)
    if a.ndim != 2:
        raise _dgmn.DgmnError(f"{what} must be a 2-D mask, got shape {a.shape}")
    if shape is not None and a.shape != shape:
        raise _dgmn.DgmnError(f"{what} has shape {a.shape}, expected {shape}")
    return a.astype(bool, copy=False)


def _dilate(mask: np.ndarray, r: int) -> np.ndarray:
    """Square dilation by ``r`` px (a max filter by cumulative shifts)."""
    if r <= 0:
        return mask.copy()
    out = mask.copy()
    for axis in (0, 1):
        acc = out.copy()
        for s in range(1, r + 1):
            acc[(slice(s, None),) if axis == 0 else (slice(None), slice(s, None))] |= out[
                (slice(None, -s),) if axis == 0 else (slice(None), slice(None, -s))
            ]
            acc[(slice(None, -s),) if axis == 0 else (slice(None), slice(None, -s))] |= out[
                (slice(s, None),) if axis == 0 else (slice(None), slice(s, None))
            ]
        out = acc
    return out


def segment(
    image: Any,
    *,
    level: float = 0.5,
    keep_edge: bool = False,
    closing_radius_px: float = 200.0,
    min_area_px: int = 20,
    margin_px: int = 3,
) -> Segmentation:
    """The drop mask of a backlit image (the truth of the segmentation measures).

    The backlight is a grey-level closing of radius ``closing_radius_px`` (objects up to twice
    that across are filled); pixels darker than ``level`` times it are objects; holes are
    filled (the bright spot of a transparent drop is part of the drop); objects of fewer than
    ``min_area_px`` pixels are dropped. Drops, ligaments and satellites form ``mask``. Objects
    touching the image's edge (the nozzle) and faint ones (never darker than 0.4 of the
    backlight: dust, out-of-focus specks) go to ``dont_care``, grown by ``margin_px``; with
    ``keep_edge=True`` (crops of a scene, where a drop may be cut by the border) edge objects
    are drops too.

    Half the backlight is where a sharp edge's profile crosses its midpoint, so on a sharp
    camera the boundary is that of the drop; the segmentation's dependence on the level is
    measured by calling this at other levels.
    """
    img = _as_image(image, "image")
    lv = float(level)
    if not 0.0 < lv < 1.0:
        raise _dgmn.DgmnError(f"level={level} must be in (0, 1)")
    a = _dgmn.analyze_frame(
        img,
        object_level=lv,
        drop_level=min(0.4, lv),
        closing_radius_px=float(closing_radius_px),
        min_area_px=int(min_area_px),
    )
    labels = np.asarray(a["labels"])
    kinds = {o["number"]: o["kind"] for o in a["objects"]}
    drop_numbers = [n for n, k in kinds.items() if k in DROP_KINDS or (keep_edge and k == "edge")]
    other_numbers = [n for n in kinds if n not in drop_numbers]
    mask = np.isin(labels, drop_numbers) if drop_numbers else np.zeros(labels.shape, bool)
    dc = np.isin(labels, other_numbers) if other_numbers else np.zeros(labels.shape, bool)
    dc = _dilate(dc, int(margin_px)) & ~mask
    return Segmentation(mask=mask, dont_care=dc, objects=list(a["objects"]), labels=labels)


def main_component(mask: Any, near: Optional[np.ndarray] = None) -> np.ndarray:
    """The largest 8-connected component of ``mask``; with ``near`` (a bool mask), the one
    overlapping ``near`` the most (the largest if none overlaps). Empty for an empty mask."""
    m = _as_mask(mask, "mask")
    labels, areas = _dgmn.label_mask(np.ascontiguousarray(m))
    labels = np.asarray(labels)
    if not areas:
        return np.zeros(m.shape, bool)
    k = int(np.argmax(areas)) + 1
    if near is not None:
        counts = np.bincount(labels[near], minlength=len(areas) + 1)
        counts[0] = 0
        if counts.max() > 0:
            k = int(np.argmax(counts))
    return labels == k


def _diameter(m: np.ndarray) -> float:
    return float(2.0 * np.sqrt(m.sum() / np.pi))


def _centroid(m: np.ndarray) -> Optional[np.ndarray]:
    if not m.any():
        return None
    r, c = np.nonzero(m)
    return np.array([c.mean(), r.mean()])


def mask_scores(pred: Any, truth: Any, *, dont_care: Optional[Any] = None) -> Dict[str, Any]:
    """IoU of ``pred`` against ``truth`` (bool masks; pixels of ``dont_care`` excluded), and the
    equivalent-diameter error ``|d_pred - d_truth|`` (``d = 2 sqrt(area / pi)``) and centroid
    error (px) of the main drop: the truth's largest component against the predicted component
    overlapping it most. An empty prediction has IoU 0, a diameter error of the truth's diameter
    and a centroid error of ``None``."""
    t = _as_mask(truth, "truth")
    p = _as_mask(pred, "pred", t.shape)
    valid = np.ones(t.shape, bool)
    if dont_care is not None:
        valid = ~_as_mask(dont_care, "dont_care", t.shape)
    pv, tv = p & valid, t & valid
    union = int((pv | tv).sum())
    iou = 1.0 if union == 0 else float((pv & tv).sum() / union)
    tm = main_component(tv)
    pm = main_component(pv, near=tm)
    d_t, d_p = _diameter(tm), _diameter(pm)
    ct, cp = _centroid(tm), _centroid(pm)
    cerr = None if ct is None or cp is None else float(np.hypot(*(cp - ct)))
    return {
        "iou": iou,
        "diameter_err_px": float(abs(d_p - d_t)),
        "centroid_err_px": cerr,
        "diameter_truth_px": d_t,
        "diameter_pred_px": d_p,
    }


def gaussian_blur(image: Any, sigma: float) -> np.ndarray:
    """Separable Gaussian blur (reflected borders), radius ``ceil(3 sigma)``."""
    img = _as_image(image, "image").astype(np.float64)
    if sigma <= 0:
        return img.astype(np.float32)
    r = int(np.ceil(3.0 * sigma))
    x = np.arange(-r, r + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma) ** 2)
    k /= k.sum()
    out = img
    for axis in (0, 1):
        pad = [(0, 0), (0, 0)]
        pad[axis] = (r, r)
        p = np.pad(out, pad, mode="reflect" if out.shape[axis] > r else "edge")
        acc = np.zeros_like(out)
        n = out.shape[axis]
        for i, w in enumerate(k):
            sl = [slice(None), slice(None)]
            sl[axis] = slice(i, i + n)
            acc += w * p[tuple(sl)]
        out = acc
    return out.astype(np.float32)


def gradient_magnitude(image: Any, sigma: float = 1.5) -> np.ndarray:
    """``|grad (G_sigma * image)|`` by central differences."""
    s = gaussian_blur(image, sigma).astype(np.float64)
    gy, gx = np.gradient(s)
    return np.hypot(gx, gy).astype(np.float32)


def flat_region(objects: Any, *, margin_px: int = 24, edge_px: int = 8) -> np.ndarray:
    """The flat background: pixels farther than ``margin_px`` from every pixel of ``objects``
    (a bool mask of drops and don't-care pixels) and ``edge_px`` from the image border."""
    o = _as_mask(objects, "objects")
    flat = ~_dilate(o, int(margin_px))
    if edge_px > 0:
        flat[:edge_px, :] = False
        flat[-edge_px:, :] = False
        flat[:, :edge_px] = False
        flat[:, -edge_px:] = False
    return flat


def noise_sigma(image: Any, flat: Any, *, block: int = 16, min_blocks: int = 4) -> Optional[float]:
    """The noise σ of ``image`` in the flat region: in every ``block`` x ``block`` block lying
    wholly in ``flat``, the standard deviation of the residual after a least-squares plane (the
    backlight's slope removed); the median over blocks. All spatial frequencies above the
    block's count, so correlated (JPEG, demosaiced or smoothed-but-left) noise is not missed.
    ``None`` with fewer than ``min_blocks`` blocks."""
    img = _as_image(image, "image").astype(np.float64)
    f = _as_mask(flat, "flat", img.shape)
    h, w = img.shape
    yy, xx = np.mgrid[0:block, 0:block].astype(np.float64)
    basis = np.stack([np.ones(block * block), xx.ravel(), yy.ravel()], axis=1)
    pinv = np.linalg.pinv(basis)
    sig = []
    for y0 in range(0, h - block + 1, block):
        for x0 in range(0, w - block + 1, block):
            if not f[y0 : y0 + block, x0 : x0 + block].all():
                continue
            v = img[y0 : y0 + block, x0 : x0 + block].ravel()
            r = v - basis @ (pinv @ v)
            sig.append(np.sqrt((r**2).sum() / (v.size - 3)))
    if len(sig) < min_blocks:
        return None
    return float(np.median(sig))


def method_noise(
    noisy: Any, output: Any, *, region: Optional[Any] = None, sigma: float = 1.5
) -> Dict[str, Any]:
    """The method noise ``r = noisy - output`` (Buades, Coll & Morel 2005): a denoiser that
    removes only noise leaves a residual with no image structure. Returns ``corr``: the Pearson
    correlation over ``region`` (default: the whole image) of ``|r|`` with the gradient
    magnitude of the smoothed input (≈ 0 for a noise-only residual, clearly positive when
    edges were removed too); ``flagged``: ``corr > METHOD_NOISE_FLAG``; ``sigma``: the
    residual's standard deviation."""
    x = _as_image(noisy, "noisy").astype(np.float64)
    y = _as_image(output, "output").astype(np.float64)
    if x.shape != y.shape:
        raise _dgmn.DgmnError(f"output has shape {y.shape}, the input {x.shape}")
    m = np.ones(x.shape, bool) if region is None else _as_mask(region, "region", x.shape)
    r = x - y
    g = gradient_magnitude(x, sigma).astype(np.float64)
    a, b = np.abs(r[m]), g[m]
    if a.size < 16 or a.std() == 0 or b.std() == 0:
        corr = 0.0
    else:
        corr = float(np.corrcoef(a, b)[0, 1])
    return {"corr": corr, "flagged": bool(corr > METHOD_NOISE_FLAG), "sigma": float(r[m].std())}


def edge_slope(image: Any, drops: Any, *, sigma: float = 0.7) -> Optional[float]:
    """How steep the drops' outline is: the 90th percentile, over a 3-px band about the outline
    of ``drops`` (a bool mask), of the gradient magnitude of ``G_sigma * image``, divided by the
    drop's
    contrast (the median outside the drops minus the median inside them). Inversely
    proportional to the edge width: a blurred image has a smaller slope, a sharpened one a
    larger. ``None`` without an outline."""
    img = _as_image(image, "image")
    d = _as_mask(drops, "drops", img.shape)
    outline = d & _dilate(~d, 1)
    if not outline.any() or d.all():
        return None
    contrast = float(np.median(img[~d]) - np.median(img[d]))
    if contrast <= 0:
        return None
    g = gradient_magnitude(img, sigma)
    # The outline pixels and their outer neighbours: the steepest part straddles the boundary.
    band = _dilate(outline, 1)
    return float(np.percentile(g[band], 90) / contrast)


def _drop_stats(img: np.ndarray, truth_main: np.ndarray, flat: np.ndarray) -> Dict[str, float]:
    seg = segment(img, keep_edge=True, closing_radius_px=max(img.shape) * 0.6)
    m = main_component(seg.mask, near=truth_main)
    core = truth_main & ~_dilate(~truth_main, 4)
    bg = float(np.median(img[flat])) if flat.any() else float("nan")
    dark = float(np.percentile(img[core], 10)) if core.any() else float("nan")
    return {"diameter": _diameter(m), "contrast": bg - dark}


def denoise_scores(
    noisy: Any,
    output: Any,
    *,
    drops: Any,
    dont_care: Optional[Any] = None,
    flat_margin_px: int = 24,
    bins: int = 8,
) -> Dict[str, Any]:
    """The no-reference denoising measures of ``output`` (a network's clean estimate) against
    its input ``noisy`` (a real frame or a window of it). ``drops``: the truth drop mask
    (:func:`segment`); ``dont_care``: pixels to ignore (the nozzle).

    * ``noise_left``: :func:`noise_sigma` of the output over that of the input, in the flat
      background (0 = all noise removed, 1 = none).
    * ``method_noise_corr``, ``method_noise_flagged``: :func:`method_noise` over the valid
      pixels.
    * ``nlf_ratio``: the residual's σ over the input's measured noise level function
      (:func:`dgmn.estimate_noise`), median over ``bins`` intensity bins of the output (1 = the
      residual is as strong as the photograph's noise at every level; ``None`` when the noise
      could not be measured).
    * ``edge_sharpening``: :func:`edge_slope` of the output over that of the input (1 = the
      outline kept, above 1 = the network sharpened it: part of the method noise is then the
      blur it removed, not noise).
    * ``diameter_change_px``, ``contrast_ratio``: the main drop's equivalent diameter
      (segmented at half the backlight) of the output minus that of the input, and the
      drop's contrast (flat background median minus the 10th percentile of the drop's core)
      of the output over the input's.
    """
    x = _as_image(noisy, "noisy")
    y = _as_image(output, "output")
    if x.shape != y.shape:
        raise _dgmn.DgmnError(f"output has shape {y.shape}, the input {x.shape}")
    d = _as_mask(drops, "drops", x.shape)
    dc = np.zeros(x.shape, bool) if dont_care is None else _as_mask(dont_care, "dont_care", x.shape)
    flat = flat_region(d | dc, margin_px=flat_margin_px)
    s_in, s_out = noise_sigma(x, flat), noise_sigma(y, flat)
    noise_left = None if not s_in or s_out is None else s_out / s_in
    valid = ~dc
    mn = method_noise(x, y, region=valid)
    # Residual σ per output-intensity bin against the photograph's NLF.
    nlf_ratio = None
    try:
        est = _dgmn.estimate_noise(x)
        a_, b_ = float(est["a"]), float(est["b"])
        r = (x.astype(np.float64) - y)[valid]
        level = y[valid].astype(np.float64)
        edges = np.quantile(level, np.linspace(0, 1, bins + 1))
        ratios = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (level >= lo) & (level <= hi)
            if sel.sum() < 64:
                continue
            rs = r[sel]
            s_res = 1.4826 * np.median(np.abs(rs - np.median(rs)))
            var = a_ * float(np.median(level[sel])) + b_
            if var > 0:
                ratios.append(s_res / np.sqrt(var))
        if ratios:
            nlf_ratio = float(np.median(ratios))
    except _dgmn.DgmnError:
        pass
    tm = main_component(d)
    st_in, st_out = _drop_stats(x, tm, flat), _drop_stats(y, tm, flat)
    e_in, e_out = edge_slope(x, d), edge_slope(y, d)
    return {
        "noise_left": noise_left,
        "noise_sigma_in": s_in,
        "noise_sigma_out": s_out,
        "method_noise_corr": mn["corr"],
        "method_noise_flagged": mn["flagged"],
        "nlf_ratio": nlf_ratio,
        "diameter_change_px": st_out["diameter"] - st_in["diameter"],
        "contrast_ratio": (st_out["contrast"] / st_in["contrast"])
        if st_in["contrast"] > 0
        else None,
        "edge_sharpening": (e_out / e_in) if e_in and e_out is not None else None,
    }
