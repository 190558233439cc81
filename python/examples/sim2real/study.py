"""The sim-to-real study: networks trained only on synthetic pairs, judged only on real frames.

Run by ``cargo xtask sim2real`` (which builds the camera models from the training frames with
``dgmn camera`` first); it can be run by hand too:

    python study.py --camera CAM --camera-white CAM_WHITE --test-frames DIR --out DIR [--quick]

Sources (the same U-Net, budget and seeds for each):

* ``camera``: ``dgmn.synth.Pairs(camera=CAM)`` -- the camera model of the training frames;
* ``camera_white``: the same with the camera model fitted with white noise (no texture);
* ``paper``: the paper's manual BDDF -- model M1 at Table 3's centre, eq.-1 noise, procedural
  scenes, no jitter;
* ``generic``: BasicSR-style -- Gaussian blur of random width, white Gaussian noise of random
  level and JPEG of random quality, on the same procedural scenes.

Writes ``sim2real.json``, ``sim2real.md``, ``truth.png`` and ``outputs_<source>.png`` to
``--out``. Needs torch, numpy, pillow and the ``dgmn`` package.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import os
import platform
import sys
import time
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np
import torch
from PIL import Image

import dgmn
from dgmn import eval as ev

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import checkpoint  # noqa: E402
from nets import PairBank, UNet, parameter_count, predict, train  # noqa: E402

SOURCES = ("camera", "paper", "generic", "camera_white")
#: Table 3's centre (the paper's manual BDDF is model M1 there).
TABLE3_CENTRE = {"na": 0.0895, "kd": 71, "ks": 0.54, "gk": 71, "gs": 5.5, "kv": 42.5, "theta": 90.0}
SEG_KEYS = ("iou", "diameter_err_px", "centroid_err_px")
DEN_KEYS = (
    "noise_left",
    "method_noise_corr",
    "nlf_ratio",
    "edge_sharpening",
    "diameter_change_px",
    "contrast_ratio",
)
#: For each measure: +1 when higher is better, -1 when lower is better, 0 when closer to a value.
BETTER = {
    "iou": 1,
    "diameter_err_px": -1,
    "centroid_err_px": -1,
    "noise_left": -1,
    "method_noise_corr": -1,
}


# ----------------------------------------------------------------------------- data sources


def generic_degrade(sharp: np.ndarray, seed: int, index: int, noise: bool = True) -> np.ndarray:
    """BasicSR-style degradation of one sharp image: Gaussian blur σ ~ U(0.2, 3) px, white
    Gaussian noise σ ~ U(0.002, 0.04), JPEG quality ~ U(30, 95); seeded by (seed, index).
    ``noise=False``: the same blur alone (the noise-free target)."""
    rng = np.random.default_rng([seed, index, 0x6E6])
    x = ev.gaussian_blur(sharp, float(rng.uniform(0.2, 3.0))).astype(np.float64)
    if not noise:
        return np.clip(x, 0, 1).astype(np.float32)
    x = x + float(rng.uniform(0.002, 0.04)) * rng.standard_normal(x.shape)
    q = int(rng.integers(30, 96))
    u8 = np.clip(np.round(x * 255.0), 0, 255).astype(np.uint8)
    buf = io.BytesIO()
    Image.fromarray(u8).save(buf, format="JPEG", quality=q)
    buf.seek(0)
    return np.asarray(Image.open(buf), dtype=np.float32) / 255.0


def make_bank(source: str, args: argparse.Namespace, seed: int) -> Tuple[PairBank, Dict[str, Any]]:
    """The training pairs of ``source`` for ``seed`` (the data seed is the network's seed)."""
    n, size = args.pairs, args.size
    if source in ("camera", "camera_white"):
        cam = args.camera if source == "camera" else args.camera_white
        ds = dgmn.synth.Pairs(camera=cam, count=n, seed=seed, size=size)
        desc = f"dgmn.synth.Pairs(camera={cam!r}, size={size})"
    else:
        p = dgmn.Params.from_dict(TABLE3_CENTRE)
        ds = dgmn.synth.Pairs(params=p, model="m1", jitter=0.0, count=n, seed=seed, size=size)
        desc = f"dgmn.synth.Pairs(params=Table 3 centre, model='m1', jitter=0, size={size})"
    bank = PairBank.from_pairs(ds, target=args.target)
    if source == "generic":
        sharp = np.stack([ds[i][1][0] for i in range(n)])
        bank.degraded = np.stack([generic_degrade(s, seed, i) for i, s in enumerate(sharp)])
        if args.target == "noise_free":
            bank.sharp = np.stack([generic_degrade(s, seed, i, noise=False) for i, s in enumerate(sharp)])
        desc += " sharp images; blur U(0.2,3) px, white noise U(0.002,0.04), JPEG q U(30,95)"
    info = {
        "pairs": n,
        "size": size,
        "made_by": desc,
        "degraded_median": float(np.median(bank.degraded)),
        "mask_fraction": float(bank.mask.mean()),
    }
    return bank, info


# ----------------------------------------------------------------------------- test frames


def load_frames(folder: str) -> List[Tuple[str, np.ndarray]]:
    names = dgmn.list_images(folder)
    if not names:
        raise SystemExit(f"no images in --test-frames {folder}")
    out = []
    for name in names:
        path = name if os.path.isabs(name) else os.path.join(folder, name)
        out.append((os.path.basename(name), np.asarray(dgmn.read_image(path), dtype=np.float32)))
    return out


def truth_of(name: str, frame: np.ndarray, margin: int) -> Dict[str, Any]:
    """The truth mask, don't-care pixels and evaluation window of one test frame, and how much
    the truth moves with the threshold (IoU of levels 0.4 and 0.6 against 0.5)."""
    seg = ev.segment(frame)
    if not seg.mask.any():
        raise SystemExit(f"test frame {name}: no drop found (is it a backlit droplet frame?)")
    rows, cols = np.nonzero(seg.mask)
    h, w = frame.shape
    y0, y1 = max(0, rows.min() - margin), min(h, rows.max() + 1 + margin)
    x0, x1 = max(0, cols.min() - margin), min(w, cols.max() + 1 + margin)
    win = (slice(y0, y1), slice(x0, x1))
    check = {}
    for lv in (0.4, 0.6):
        other = ev.segment(frame, level=lv)
        check[f"iou_level_{lv}"] = ev.mask_scores(
            other.mask[win], seg.mask[win], dont_care=seg.dont_care[win] | other.dont_care[win]
        )["iou"]
    return {
        "name": name,
        "window": [int(x0), int(y0), int(x1 - x0), int(y1 - y0)],
        "image": frame[win],
        "mask": seg.mask[win],
        "dont_care": seg.dont_care[win],
        "objects": [
            {k: o[k] for k in ("number", "kind", "area", "equivalent_diameter")}
            for o in seg.objects
            if o["kind"] != "edge"
        ],
        "check": check,
    }


# ----------------------------------------------------------------------------- statistics


def median(v: Sequence[Optional[float]]) -> Optional[float]:
    x = [float(a) for a in v if a is not None and np.isfinite(a)]
    return float(np.median(x)) if x else None


def sign_flip_p(d: Sequence[float]) -> Optional[float]:
    """Two-sided exact sign-flip permutation test of the mean of paired differences ``d``
    (Monte Carlo with 20000 flips above 16 pairs)."""
    d = np.asarray([x for x in d if x is not None and np.isfinite(x)], dtype=np.float64)
    if d.size == 0:
        return None
    obs = abs(d.mean())
    if d.size <= 16:
        signs = np.array(list(itertools.product((1.0, -1.0), repeat=d.size)))
    else:
        signs = np.random.default_rng(0).choice((1.0, -1.0), size=(20000, d.size))
    stats = np.abs((signs * d).mean(axis=1))
    return float((stats >= obs - 1e-12).mean())


# ----------------------------------------------------------------------------- figures


def _rgb(gray: np.ndarray) -> np.ndarray:
    g = np.clip(gray, 0, 1)
    return np.repeat((g * 255).astype(np.uint8)[..., None], 3, axis=2)


def _edges(mask: np.ndarray) -> np.ndarray:
    m = mask.astype(bool)
    e = np.zeros_like(m)
    e[1:, :] |= m[1:, :] != m[:-1, :]
    e[:, 1:] |= m[:, 1:] != m[:, :-1]
    return e


def panel(rows: List[List[np.ndarray]], path: str, tile: int = 256) -> None:
    """A grid of RGB tiles (each resized to ``tile`` px high), written as PNG."""
    out_rows = []
    for r in rows:
        tiles = []
        for t in r:
            im = Image.fromarray(t)
            s = tile / im.height
            tiles.append(np.asarray(im.resize((max(1, int(im.width * s)), tile), Image.NEAREST)))
        sep = np.full((tile, 4, 3), 255, np.uint8)
        out_rows.append(np.concatenate(sum([[t, sep] for t in tiles], [])[:-1], axis=1))
    width = max(r.shape[1] for r in out_rows)
    out_rows = [np.pad(r, ((0, 4), (0, width - r.shape[1]), (0, 0)), constant_values=255) for r in out_rows]
    Image.fromarray(np.concatenate(out_rows, axis=0)).save(path)


def overlay(gray: np.ndarray, pred: Optional[np.ndarray], truth: np.ndarray, dont_care: np.ndarray) -> np.ndarray:
    """Truth outline in green, prediction in red, don't-care tinted blue."""
    rgb = _rgb(gray).copy()
    rgb[dont_care] = (rgb[dont_care] * 0.5 + np.array([0, 0, 127])).astype(np.uint8)
    rgb[_edges(truth)] = (0, 220, 0)
    if pred is not None:
        rgb[_edges(pred)] = (255, 0, 0)
    return rgb


# ----------------------------------------------------------------------------- the study


def main(argv: Optional[Sequence[str]] = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--camera", required=True, help="camera model of the training frames (dgmn camera --out)")
    ap.add_argument("--camera-white", required=True, help="the same frames' camera model fitted with white noise")
    ap.add_argument("--test-frames", required=True, help="folder of real frames the camera model never saw")
    ap.add_argument("--out", required=True)
    ap.add_argument("--quick", action="store_true", help="a quarter of the steps and pairs")
    ap.add_argument(
        "--fresh",
        action="store_true",
        help="train every network again (default: reuse OUT/trainings/ of an earlier run with the same settings)",
    )
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--steps", type=int, default=None, help="training steps per network (default 600, quick 150)")
    ap.add_argument("--pairs", type=int, default=None, help="training pairs per source and seed (default 384, quick 128)")
    ap.add_argument(
        "--size",
        type=int,
        default=384,
        help="side of the training pairs (384: most camera pairs reach the nozzle, as the frames do; was 256)",
    )
    ap.add_argument("--crop", type=int, default=96, help="side of the training crops")
    ap.add_argument(
        "--foreground",
        type=float,
        default=1.0 / 3.0,
        help="share of training crops centred on a drop pixel, the rest uniform (nnU-Net's "
        "foreground oversampling, a third there too; 0: all uniform, the default before 384-px pairs)",
    )
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--width", type=int, default=16, help="U-Net width (16: about 0.48 M parameters)")
    ap.add_argument("--threads", type=int, default=0, help="torch threads (default: all cores)")
    ap.add_argument("--sources", default=",".join(SOURCES))
    ap.add_argument(
        "--target",
        choices=("sharp", "noise_free"),
        default="sharp",
        help="the clean target: the sharp ideal (denoise and deblur) or the noise-free degraded image (denoise only)",
    )
    args = ap.parse_args(argv)
    args.steps = args.steps or (150 if args.quick else 600)
    args.pairs = args.pairs or (128 if args.quick else 384)
    if args.seeds < 1:
        raise SystemExit("--seeds must be at least 1")
    sources = [s for s in args.sources.split(",") if s]
    for s in sources:
        if s not in SOURCES:
            raise SystemExit(f"--sources: unknown source {s!r} (known: {', '.join(SOURCES)})")
    if args.threads:
        torch.set_num_threads(args.threads)
    os.makedirs(args.out, exist_ok=True)
    t0 = time.time()
    log = lambda m: print(f"[{time.time() - t0:7.1f} s] {m}", flush=True)  # noqa: E731

    frames = load_frames(args.test_frames)
    truths = [truth_of(n, f, margin=64) for n, f in frames]
    log(f"{len(truths)} test frames; truth windows " + ", ".join(f"{t['window'][2]}x{t['window'][3]}" for t in truths))
    panel(
        [[_rgb(t["image"]), overlay(t["image"], None, t["mask"], t["dont_care"])] for t in truths],
        os.path.join(args.out, "truth.png"),
    )

    runs: List[Dict[str, Any]] = []  # one per (source, seed, frame)
    banks: Dict[str, Any] = {}
    figs: Dict[str, List[List[np.ndarray]]] = {}
    train_log: Dict[str, List[Dict[str, Any]]] = {}
    frames_digest = checkpoint.digest(
        [t["name"].encode() for t in truths]
        + [np.ascontiguousarray(t[k]).tobytes() for t in truths for k in ("image", "mask", "dont_care")]
    )
    here = os.path.dirname(os.path.abspath(__file__))
    code_digest = checkpoint.file_digest([os.path.join(here, "nets.py"), os.path.abspath(__file__)])
    kept_count = 0
    for source in sources:
        for seed in range(args.seeds):
            key = training_key(args, source, seed, frames_digest, code_digest)
            kept_path = checkpoint.path_of(args.out, source, seed)
            if args.fresh:
                kept, why = None, ("--fresh" if os.path.exists(kept_path) else "none kept")
            else:
                kept, why = checkpoint.load(kept_path, key)
            if kept is not None:
                record, tiles = kept
                banks.setdefault(source, record["bank"])
                train_log.setdefault(source, []).append(record["log"])
                runs.extend(record["runs"])
                if seed == 0:
                    figs[source] = tiles
                log(f"{source} seed {seed}: kept from {kept_path} (trained before with these settings)")
                kept_count += 1
                continue
            if why != "none kept":
                log(f"{source} seed {seed}: training again ({kept_path}: {why})")
            tb = time.time()
            bank, info = make_bank(source, args, seed)
            banks.setdefault(source, info)
            torch.manual_seed(seed)
            net = UNet(args.width)  # initialised from the seed
            tt = time.time()
            last = train(
                net, bank, steps=args.steps, batch=args.batch, crop=args.crop, seed=seed, foreground=args.foreground
            )
            te = time.time()
            train_log.setdefault(source, []).append(
                {"seed": seed, "data_s": tt - tb, "train_s": te - tt, **last}
            )
            for t in truths:
                clean, mask = predict(net, t["image"])
                seg = ev.mask_scores(mask, t["mask"], dont_care=t["dont_care"])
                den = ev.denoise_scores(t["image"], clean, drops=t["mask"], dont_care=t["dont_care"])
                runs.append({"source": source, "seed": seed, "frame": t["name"], **{k: seg[k] for k in SEG_KEYS},
                             **{k: den[k] for k in DEN_KEYS}, "noise_sigma_in": den["noise_sigma_in"],
                             "noise_sigma_out": den["noise_sigma_out"], "method_noise_flagged": den["method_noise_flagged"]})
                if seed == 0:
                    figs.setdefault(source, []).append(
                        [_rgb(t["image"]), _rgb(clean), overlay(t["image"], mask, t["mask"], t["dont_care"])]
                    )
            sel = [r for r in runs if r["source"] == source and r["seed"] == seed]
            checkpoint.save(
                kept_path,
                key,
                {"bank": info, "log": train_log[source][-1], "runs": sel},
                figs.get(source) if seed == 0 else None,
            )
            log(
                f"{source} seed {seed}: data {tt - tb:.0f} s, train {te - tt:.0f} s (loss {last['loss']:.4f}); "
                f"IoU {median([r['iou'] for r in sel]):.3f}, noise left {median([r['noise_left'] for r in sel])}, "
                f"method-noise corr {median([r['method_noise_corr'] for r in sel]):.3f}"
            )
        panel(figs[source], os.path.join(args.out, f"outputs_{source}.png"))

    # Aggregates: median over (frame, seed); spread = range of the per-seed medians.
    result: Dict[str, Any] = {"segmentation": {}, "denoising": {}}
    for task, keys in (("segmentation", SEG_KEYS), ("denoising", DEN_KEYS)):
        for source in sources:
            rs = [r for r in runs if r["source"] == source]
            entry: Dict[str, Any] = {}
            for k in keys:
                entry[k] = median([r[k] for r in rs])
                per_seed = [median([r[k] for r in rs if r["seed"] == s]) for s in range(args.seeds)]
                ps = [p for p in per_seed if p is not None]
                entry[f"{k}_per_seed"] = per_seed
                entry[f"{k}_spread"] = (max(ps) - min(ps)) if ps else None
            result[task][source] = entry

    # Paired tests: per (frame, seed) unit, camera against every other source.
    tests: Dict[str, Any] = {}
    if "camera" in sources:
        for other in sources:
            if other == "camera":
                continue
            tests[other] = {}
            for k in SEG_KEYS + DEN_KEYS:
                d = []
                for r in runs:
                    if r["source"] != "camera":
                        continue
                    o = next(x for x in runs if x["source"] == other and x["seed"] == r["seed"] and x["frame"] == r["frame"])
                    if r[k] is not None and o[k] is not None:
                        d.append(float(r[k]) - float(o[k]))
                tests[other][k] = {"median_diff": median(d), "n": len(d), "p_sign_flip": sign_flip_p(d)}
    result["paired_tests_camera_minus"] = tests

    # The issue's targets, checked from the numbers above.
    def beats(a: str, b: str, task: str, k: str) -> Optional[bool]:
        ea, eb = result[task].get(a), result[task].get(b)
        if not ea or not eb or ea[k] is None or eb[k] is None:
            return None
        spread = max(ea[f"{k}_spread"] or 0.0, eb[f"{k}_spread"] or 0.0)
        return bool(BETTER[k] * (ea[k] - eb[k]) > spread)

    def no_higher(a: str, b: str, k: str) -> Optional[bool]:
        ea, eb = result["denoising"].get(a), result["denoising"].get(b)
        if not ea or not eb or ea[k] is None or eb[k] is None:
            return None
        return bool(ea[k] <= eb[k] + max(ea[f"{k}_spread"] or 0.0, eb[f"{k}_spread"] or 0.0))

    targets: Dict[str, Any] = {}
    for other in ("paper", "generic"):
        targets[f"camera_vs_{other}"] = {
            "iou": beats("camera", other, "segmentation", "iou"),
            "diameter_err_px": beats("camera", other, "segmentation", "diameter_err_px"),
            "noise_left": beats("camera", other, "denoising", "noise_left"),
            "method_noise_corr_no_higher": no_higher("camera", other, "method_noise_corr"),
        }
    targets["camera_vs_camera_white"] = {
        "noise_left": beats("camera", "camera_white", "denoising", "noise_left"),
        "method_noise_corr": beats("camera", "camera_white", "denoising", "method_noise_corr"),
    }
    result["targets"] = targets
    result["truth"] = [{"frame": t["name"], "window": t["window"], "objects": t["objects"], **t["check"]} for t in truths]
    result["runs"] = runs
    result["training"] = {"sources": banks, "log": train_log}
    result["settings"] = {
        "seeds": args.seeds, "steps": args.steps, "pairs": args.pairs, "size": args.size, "crop": args.crop,
        "batch": args.batch, "foreground": args.foreground, "width": args.width, "target": args.target, "parameters": parameter_count(UNet(args.width)),
        "torch": torch.__version__, "threads": torch.get_num_threads(), "dgmn": dgmn.__version__,
        "machine": f"{platform.processor() or platform.machine()} ({os.cpu_count()} cores)",
        "camera": args.camera, "camera_white": args.camera_white, "test_frames": args.test_frames,
        "quick": args.quick, "wall_s": time.time() - t0,
        "kept_trainings": kept_count, "trainings": len(sources) * args.seeds,
    }
    with open(os.path.join(args.out, "sim2real.json"), "w", encoding="utf-8") as f:
        json.dump(result, f, indent=1)
    with open(os.path.join(args.out, "sim2real.md"), "w", encoding="utf-8") as f:
        f.write(report_md(result, sources))
    log(f"wrote {os.path.join(args.out, 'sim2real.json')} and sim2real.md")
    print(report_md(result, sources))
    return 0


def _fmt(v: Any, nd: int = 3) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "met" if v else "missed"
    return f"{v:.{nd}f}"


def training_key(
    args: argparse.Namespace, source: str, seed: int, frames_digest: str, code_digest: str
) -> Dict[str, Any]:
    """Everything that decides one training's record: a kept record is reused only under the
    same key (``checkpoint``)."""
    key: Dict[str, Any] = {
        "version": checkpoint.VERSION, "source": source, "seed": seed, "steps": args.steps,
        "pairs": args.pairs, "size": args.size, "crop": args.crop, "batch": args.batch,
        "foreground": args.foreground, "width": args.width, "target": args.target,
        "threads": torch.get_num_threads(), "torch": torch.__version__, "dgmn": dgmn.__version__,
        "test_frames": frames_digest, "code": code_digest,
    }
    if source in ("camera", "camera_white"):
        cam = args.camera if source == "camera" else args.camera_white
        key["camera_model"] = checkpoint.file_digest([os.path.join(cam, "camera.toml")])
    return key


COLLAPSED_IOU = 0.1


def collapsed_trainings(runs: Sequence[Dict[str, Any]]) -> List[Tuple[str, int, float]]:
    """(source, seed, median IoU) of each training whose median IoU over the test frames is
    below ``COLLAPSED_IOU``, in the order the runs list them."""
    by: Dict[Tuple[str, int], List[float]] = {}
    for run in runs:
        by.setdefault((run["source"], run["seed"]), []).append(run["iou"])
    out = []
    for (src, seed), ious in by.items():
        med = float(np.median(ious))
        if med < COLLAPSED_IOU:
            out.append((src, seed, med))
    return out


def report_md(r: Dict[str, Any], sources: Sequence[str]) -> str:
    s = r["settings"]
    lines = [
        "# Sim-to-real: networks trained only on synthetic pairs, scored on real frames",
        "",
        f"U-Net of {s['parameters']} parameters, {s['steps']} steps of batch {s['batch']} on {s['crop']}² crops "
        f"({s.get('foreground', 0.0):.2f} of them centred on a drop) of "
        f"{s['pairs']} pairs ({s['size']}²) per source and seed, {s['seeds']} seeds, target {s['target']}; torch {s['torch']} on "
        f"{s['threads']} threads, {s['machine']}; {s['wall_s'] / 60:.1f} min"
        + (f" ({s['kept_trainings']} of {s['trainings']} trainings kept from an earlier run)" if s.get("kept_trainings") else "")
        + ". Medians over (test frame, seed); "
        "± is the range of the per-seed medians.",
        "",
    ]
    if s.get("quick"):
        lines += [
            "**`--quick` checks the pipeline; it is not a result.** At a quarter of the steps the "
            "networks have not converged, and some predict no drop at all: read the full run "
            "(without `--quick`) for the comparison.",
            "",
        ]
    collapsed = collapsed_trainings(r.get("runs", []))
    if collapsed:
        lines += [
            "Trainings whose median IoU over the test frames is below "
            f"{COLLAPSED_IOU}: " + ", ".join(f"{src} seed {seed} ({iou:.3f})" for src, seed, iou in collapsed)
            + ". They predict no drop, or drop everywhere, on the real frames.",
            "",
        ]
    lines += [
        "## Segmentation (truth: dgmn.eval.segment of the real frame at half the backlight)",
        "",
        "| source | IoU ↑ | diameter error px ↓ | centroid error px ↓ |",
        "|---|---|---|---|",
    ]
    for src in sources:
        e = r["segmentation"][src]
        lines.append(
            f"| {src} | " + " | ".join(f"{_fmt(e[k])} ± {_fmt(e[k + '_spread'])}" for k in SEG_KEYS) + " |"
        )
    lines += [
        "",
        "## Denoising (no clean truth: measures of the output against its input)",
        "",
        "| source | noise left ↓ | method-noise corr ↓ | residual / photo NLF | edge sharpening | drop diameter change px | drop contrast ratio |",
        "|---|---|---|---|---|---|---|",
    ]
    for src in sources:
        e = r["denoising"][src]
        lines.append(
            f"| {src} | " + " | ".join(f"{_fmt(e[k])} ± {_fmt(e[k + '_spread'])}" for k in DEN_KEYS) + " |"
        )
    if r["paired_tests_camera_minus"]:
        lines += ["", "## Paired tests: camera minus each source, per (frame, seed); sign-flip p", ""]
        lines.append("| other | " + " | ".join(SEG_KEYS + DEN_KEYS) + " |")
        lines.append("|---" * (1 + len(SEG_KEYS + DEN_KEYS)) + "|")
        for other, t in r["paired_tests_camera_minus"].items():
            lines.append(
                f"| {other} | "
                + " | ".join(f"{_fmt(t[k]['median_diff'])} (p {_fmt(t[k]['p_sign_flip'], 3)})" for k in SEG_KEYS + DEN_KEYS)
                + " |"
            )
    lines += ["", "## Targets (by more than the seed spread)", ""]
    for name, t in r["targets"].items():
        lines.append(f"- {name}: " + ", ".join(f"{k} {_fmt(v)}" for k, v in t.items()))
    lines += ["", "## Truth check: IoU of the segmentation at 0.4 and 0.6 of the backlight against 0.5", ""]
    for t in r["truth"]:
        lines.append(f"- {t['frame']}: {t['iou_level_0.4']:.3f} / {t['iou_level_0.6']:.3f}, window {t['window']}")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    sys.exit(main())
