"""Map-style datasets of (degraded, sharp) pairs, generated on the fly.

Both classes work directly with ``torch.utils.data.DataLoader`` (this module
does not import torch): ``len(ds)`` and ``ds[i]`` returning two float32
numpy arrays of shape ``C x H x W`` (``torch.from_numpy`` wraps them without
a copy; the default collate function stacks them). Item ``i`` depends only
on the settings and ``i`` -- never on the worker, the order of access or the
number of workers -- so shuffling, sharding across workers or machines, and
regenerating one item all give the same bytes.

Each process builds its own Rust core (plans and buffers) on first use and
rebuilds it after a ``fork``; the objects pickle as their settings, so
``spawn`` workers receive them too. The GIL is released while an item is
rendered.
"""

from __future__ import annotations

import operator
import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _dgmn
from ._dgmn import DgmnError, Params

__all__ = ["Pairs", "DegradeFolder", "SHAPES", "write"]

#: The droplet shapes of ``dgmn synth --shapes``.
SHAPES: Tuple[str, ...] = ("round", "tail", "satellites")

PathLike = Union[str, "os.PathLike[str]"]
ParamsLike = Union[Params, Mapping[str, Any]]
RangesLike = Union[None, PathLike, Mapping[str, Tuple[float, float]]]


def _centres(params: Optional[ParamsLike], fits: Optional[Sequence[PathLike]]) -> List[Tuple[str, Params]]:
    """The fits samples are drawn around, read as ``dgmn synth --params/--fits`` reads them."""
    if params is not None and fits is not None:
        raise DgmnError("give either params= or fits=, not both (as dgmn synth --params / --fits)")
    if params is None and not fits:
        raise DgmnError("no fits given: pass params=Params(...) or fits=[fit directories]")
    if params is not None:
        p = params if isinstance(params, Params) else Params.from_dict(dict(params))
        return [("params", p)]
    out = []
    for d in fits:  # type: ignore[union-attr]
        d = os.fspath(d)
        if not os.path.isdir(d):
            raise DgmnError(f"fit directory {d} does not exist or is not a directory")
        f = os.path.join(d, "params.toml")
        if not os.path.isfile(f):
            raise DgmnError(
                f"unreadable fit directory {d}: no params.toml (is it the --out of `dgmn fit`?)"
            )
        out.append((d, Params.load(f)))
    return out


def _ranges(ranges: RangesLike) -> Union[None, str, Dict[str, Tuple[float, float]]]:
    if ranges is None or isinstance(ranges, Mapping):
        return None if ranges is None else dict(ranges)
    return os.fspath(ranges)


def _nonneg(name: str, value: Any, bits: int = 64) -> int:
    """``value`` as an integer in ``[0, 2**bits)``, or a ``DgmnError`` naming ``name`` (not
    the bare ``OverflowError`` the Rust conversion raises for ``seed=-1``)."""
    try:
        v = operator.index(value)
    except TypeError:
        raise DgmnError(f"{name} must be an integer, got {type(value).__name__}") from None
    if not 0 <= v < 2**bits:
        raise DgmnError(f"{name}={v} is out of range: it must be between 0 and 2**{bits} - 1")
    return v


class _PerProcess:
    """Holds picklable settings and a Rust core built once per process."""

    _settings: Dict[str, Any]

    def _build(self) -> Any:  # pragma: no cover - overridden
        raise NotImplementedError

    def _core(self) -> Any:
        pid = os.getpid()
        if self.__dict__.get("_pid") != pid:
            # First use in this process (a fresh object, a spawned worker, or a
            # forked child: a core inherited through fork is never reused).
            self.__dict__["_c"] = self._build()
            self.__dict__["_pid"] = pid
        return self.__dict__["_c"]

    def __getstate__(self) -> Dict[str, Any]:
        return {"_settings": self._settings}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        self._settings = state["_settings"]

    def __len__(self) -> int:
        return len(self._core())

    def _index(self, i: Any) -> int:
        try:
            i = operator.index(i)
        except TypeError:
            raise TypeError(f"dataset indices must be integers, got {type(i).__name__}") from None
        n = len(self)
        j = i + n if i < 0 else i
        if not 0 <= j < n:
            # The index as given (``ds[-11]``, not the -1 it wraps to), and the length.
            raise IndexError(
                f"index {i} is out of range for a dataset of {n} items "
                f"(valid: {-n} to {n - 1})"
            )
        return j


    def __getitem__(self, i: Any) -> Tuple[np.ndarray, np.ndarray]:
        """``(degraded, sharp)`` of item ``i``: float32 arrays ``C x H x W`` in [0, 1]."""
        return self._core().sample(self._index(i))

    def info(self, i: int) -> Dict[str, Any]:
        """Item ``i``'s row of the manifest ``dgmn synth`` writes, as a dict."""
        return self._core().plan(self._index(i))


class Pairs(_PerProcess):
    """Synthetic (degraded, sharp) droplet pairs: ``dgmn synth`` on the fly.

    ``Pairs(params=P, count=N, seed=K, size=S, shapes=..., jitter=J)`` is the
    dataset ``dgmn synth --params P.toml --count N --seed K --size S --shapes ...
    --jitter J`` writes: item ``i`` is ``(degraded, sharp)`` of its sample ``i``
    (``dgmn synth --index i``) as float32 arrays ``1 x S x S``, equal to its two
    PNGs up to their 16-bit quantisation. ``camera="CAM"`` draws the scenes of a
    camera model made by ``dgmn camera`` (``--camera``); ``fits=[dir, ...]`` those of
    fits made by ``dgmn fit`` (``--fits``), or with ``scene="procedural"`` the paper's
    droplets around their parameters. Defaults are the CLI's.

    Parameters
    ----------
    params : Params or dict, optional
        The one parameter set samples are drawn around (``--params``).
    fits : list of paths, optional
        ``dgmn fit`` output directories (``--fits``); each sample picks one.
    camera : path, optional
        A camera model directory made by ``dgmn camera`` (``--camera``).
    scene : str, optional
        ``"camera"`` (default with ``camera=`` or ``fits=``) or ``"procedural"``
        (default with ``params=``), as ``--scene``.
    count : int
        Number of items (``--count``), indices ``0 .. count-1``.
    seed : int
        Dataset seed (``--seed``).
    size : int
        Image side in pixels (``--size``).
    shapes : sequence of str
        Droplet shapes of procedural scenes, drawn uniformly (``--shapes``): round, tail,
        satellites (default all three); camera scenes refuse it.
    jitter : float, optional
        Parameter jitter as a fraction of each range (``--jitter``; default 0.1,
        0.05 with camera scenes).
    model : str
        ``m1``, ``m2``, ``m3`` or ``dgmn`` (``--model``).
    ranges : path or dict, optional
        Parameter ranges of the normalised box (``--ranges``); a dict
        ``{"theta": (-10, 10)}`` overrides single ranges of Table 3.
    px_per_um : float, optional
        Droplet generator scale (``--px-per-um``).
    """

    def __init__(
        self,
        params: Optional[ParamsLike] = None,
        *,
        fits: Optional[Sequence[PathLike]] = None,
        camera: Optional[PathLike] = None,
        scene: Optional[str] = None,
        count: int = 1000,
        seed: int = 0,
        size: int = 230,
        shapes: Optional[Sequence[str]] = None,
        jitter: Optional[float] = None,
        model: str = "dgmn",
        ranges: RangesLike = None,
        px_per_um: Optional[float] = None,
    ) -> None:
        if isinstance(shapes, str):
            shapes = shapes.split(",")
        if scene is None:
            scene = "procedural" if params is not None else "camera"
        if scene == "camera" and shapes is not None:
            raise DgmnError(
                "shapes= chooses procedural droplets: camera scenes draw the camera's own drop "
                "shapes (add scene='procedural' to use shapes= with fits=)"
            )
        if shapes is None:
            shapes = SHAPES
        if scene not in ("camera", "procedural"):
            raise DgmnError(f"scene={scene!r}: expected 'camera' or 'procedural'")
        if camera is not None and (params is not None or fits is not None):
            raise DgmnError("give camera= alone (as dgmn synth --camera), not with params= or fits=")
        if scene == "camera" and params is not None:
            raise DgmnError("scene='camera' needs camera= or fits=: a parameter set has no scene")
        if scene == "procedural" and camera is not None:
            raise DgmnError("scene='procedural' cannot be used with camera= (give fits=)")
        use_camera = scene == "camera"
        if use_camera and camera is None and not fits:
            raise DgmnError(
                "no fits given: pass params=Params(...), fits=[fit directories] or camera='CAM' "
                "(a dgmn camera --out)"
            )
        # The fit directories are checked the same way for both scenes.
        centres = [] if camera is not None else _centres(params, fits)
        self._settings = dict(
            centres=[] if use_camera else centres,
            count=_nonneg("count", count),
            seed=_nonneg("seed", seed),
            size=_nonneg("size", size),
            model=str(model),
            jitter=None if jitter is None else float(jitter),
            shapes=[str(s) for s in shapes],
            ranges=_ranges(ranges),
            px_per_um=None if px_per_um is None else float(px_per_um),
            camera=None if camera is None else os.fspath(camera),
            fit_dirs=[os.fspath(f) for f in fits] if (use_camera and fits is not None) else None,
        )
        self._core()  # validate now: bad settings raise here, not in a worker

    @classmethod
    def from_dataset(cls, root: PathLike) -> "Pairs":
        """The pairs of an existing ``dgmn synth`` dataset, from its ``dataset.toml``."""
        path = os.path.join(os.fspath(root), "dataset.toml")
        with open(path, encoding="utf-8") as f:
            text = f.read()
        self = cls.__new__(cls)
        self._settings = dict(dataset_toml=text)
        self._core()
        return self

    def _build(self) -> Any:
        s = self._settings
        if "dataset_toml" in s:
            return _dgmn._SynthCore.from_dataset_toml(s["dataset_toml"])
        return _dgmn._SynthCore(**s)

    def mask(self, i: Any) -> np.ndarray:
        """The drop mask of item ``i``'s sharp scene: a bool array ``S x S``, true on every
        drop, ligament, satellite and tail pixel (the bright spot included) -- segmentation
        labels for the pair. Camera scenes: the scene's bodies at coverage >= 1/2; procedural
        droplets: their shape rendered alone and taken below 1/2."""
        return self._core().mask(self._index(i))

    def dont_care(self, i: Any) -> np.ndarray:
        """The pixels of item ``i`` whose segmentation label is undefined: a bool array
        ``S x S``, true on a camera scene's nozzle (its side of the boundary, where its light
        is below half the open field's; :meth:`mask` is false there), as a real frame's truth
        leaves the nozzle out. All false for procedural droplets and scenes without a nozzle.
        Weight a segmentation loss by ``~dont_care``."""
        return self._core().dont_care(self._index(i))

    def noise_free(self, i: Any) -> np.ndarray:
        """Item ``i``'s degraded image without its noise: the same blur, no noise and no JPEG
        texture (float32 ``1 x S x S``) -- the target of a network that should remove the
        camera's noise but keep its blur (``pairs[i][0]`` is this plus the noise)."""
        return self._core().noise_free(self._index(i))

    def dataset_toml(self, bit_depth: int = 16) -> str:
        """The ``dataset.toml`` that ``dgmn synth`` writes for these settings."""
        return self._core().dataset_toml(bit_depth)

    def __repr__(self) -> str:
        if "_c" not in self.__dict__:  # settings that never built (repr must not raise)
            return "dgmn.synth.Pairs(<not built>)"
        return f"dgmn.synth.Pairs(len={len(self)}, size={self._core().size})"


class DegradeFolder(_PerProcess):
    """Degraded crops of a folder of sharp images (PNG, JPEG, TIFF), on the fly.

    The CLI twin is ``dgmn synth --params P --sharp-dir ROOT --count N --size S
    --seed K``. With the ``n`` images under ``root`` (sub-folders included, in
    the sorted order of :func:`dgmn.list_images`), item ``i`` crops a
    ``size x size`` window of image ``i mod n`` (``crop="random"``: a window
    drawn from ``(seed, i)``; ``"center"``: the centred one) and degrades it
    with parameters drawn around ``params`` exactly as ``Pairs`` draws them for
    sample ``i``. Returns ``(degraded, sharp)`` as float32 arrays ``C x size x
    size``: ``channels="gray"`` converts colour by the CLI's rule (C = 1),
    ``channels="all"`` degrades every colour channel with the same blur and its
    own noise (C = 3 for colour images). Images smaller than ``size`` are
    rejected when the dataset is made. ``count`` defaults to ``n``.
    """

    def __init__(
        self,
        root: PathLike,
        params: Optional[ParamsLike] = None,
        *,
        fits: Optional[Sequence[PathLike]] = None,
        size: int = 230,
        seed: int = 0,
        crop: str = "random",
        count: Optional[int] = None,
        jitter: float = 0.1,
        model: str = "dgmn",
        channels: str = "gray",
        ranges: RangesLike = None,
    ) -> None:
        self._settings = dict(
            root=os.fspath(root),
            centres=_centres(params, fits),
            count=None if count is None else _nonneg("count", count),
            seed=_nonneg("seed", seed),
            size=_nonneg("size", size),
            model=str(model),
            jitter=float(jitter),
            crop=str(crop),
            channels=str(channels),
            ranges=_ranges(ranges),
        )
        self._core()

    def _build(self) -> Any:
        return _dgmn._FolderCore(**self._settings)

    @property
    def sources(self) -> List[str]:
        """The source images (paths relative to ``root``), in item order."""
        return self._core().sources()

    def __repr__(self) -> str:
        if "_c" not in self.__dict__:
            return "dgmn.synth.DegradeFolder(<not built>)"
        return (
            f"dgmn.synth.DegradeFolder({self._settings['root']!r}, len={len(self)}, "
            f"images={len(self.sources)})"
        )


def write(
    pairs: Pairs,
    out: PathLike,
    *,
    bit_depth: int = 16,
    png_compression: str = "auto",
    format: str = "png",
    shard_size: int = 1000,
    shard: Optional[Tuple[int, int]] = None,
    threads: Optional[int] = None,
) -> Dict[str, Any]:
    """Write the dataset of ``pairs`` to ``out`` as ``dgmn synth --out OUT`` does, with the
    same writer (``dataset.toml``, ``sharp/`` and ``degraded/`` PNGs or WebDataset tar shards,
    ``manifest.csv``; resumable: complete samples already there are kept).

    ``bit_depth`` (8 or 16), ``png_compression`` (auto, fast, stored, best), ``format`` (png or
    webdataset), ``shard_size``, ``shard=(K, M)`` and ``threads`` are ``--bit-depth``,
    ``--png-compression``, ``--format``, ``--shard-size``, ``--shard K/M`` and ``--threads``.
    Returns the summary: ``samples``, ``written``, ``skipped``, ``unit``, ``elapsed`` and
    ``manifest`` (its path).
    """
    if not isinstance(pairs, Pairs):
        raise DgmnError(f"write() takes a dgmn.synth.Pairs, got {type(pairs).__name__}")
    return pairs._core().write(
        os.fspath(out),
        bit_depth=int(bit_depth),
        png_compression=str(png_compression),
        format=str(format),
        shard_size=_nonneg("shard_size", shard_size),
        shard=None if shard is None else (int(shard[0]), int(shard[1])),
        threads=None if threads is None else int(threads),
    )
