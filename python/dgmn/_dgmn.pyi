"""Type stubs of the Rust extension module ``dgmn._dgmn`` (crate ``crates/dgmn-py``)."""

import os
from typing import Any, Dict, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

_Path = Union[str, "os.PathLike[str]"]
_Image = npt.ArrayLike
_F32 = npt.NDArray[np.float32]
_Ranges = Union[None, _Path, Mapping[str, Tuple[float, float]]]
_ParamsLike = Union["Params", Mapping[str, Any]]

__version__: str
METRIC_NAMES: List[str]
DEFAULT_FIT_METRIC: str

class DgmnError(ValueError):
    """Bad input (a parameter, an image, a setting); the message names the offending value."""

class Params:
    """DGMN parameters in physical units, immutable (the TOML of ``dgmn degrade --params``)."""

    def __init__(
        self,
        *,
        na: float,
        kd: int,
        ks: float,
        gk: int,
        gs: float,
        kv: float = 0.0,
        theta: float = 90.0,
    ) -> None: ...
    @staticmethod
    def load(path: _Path) -> "Params": ...
    @staticmethod
    def from_toml(text: str) -> "Params": ...
    @staticmethod
    def from_dict(values: Mapping[str, Any]) -> "Params": ...
    @staticmethod
    def centre() -> "Params": ...
    def replace(self, **values: Any) -> "Params": ...
    def to_dict(self) -> Dict[str, Union[int, float]]: ...
    def to_toml(self) -> str: ...
    def save(self, path: _Path) -> None: ...
    def check_ranges(self, ranges: _Ranges = None, model: str = "dgmn") -> None: ...
    def airy_radius_px(self, wavelength_um: float = 0.55) -> float: ...
    @property
    def model(self) -> Optional[str]: ...
    @property
    def noise_seed(self) -> Optional[int]: ...
    @property
    def noise(self) -> Optional[Dict[str, Any]]: ...
    @property
    def ranges(self) -> Optional[Dict[str, List[float]]]: ...
    @property
    def na(self) -> float: ...
    @property
    def kd(self) -> int: ...
    @property
    def ks(self) -> float: ...
    @property
    def gk(self) -> int: ...
    @property
    def gs(self) -> float: ...
    @property
    def kv(self) -> float: ...
    @property
    def theta(self) -> float: ...
    def __eq__(self, other: object) -> bool: ...

def degrade(
    sharp: _Image,
    params: _ParamsLike,
    model: Optional[str] = None,
    seed: Optional[int] = None,
    noise: str = "model",
    fixed_sigma: Optional[float] = None,
    motion: str = "line",
    wavelength_um: float = 0.55,
) -> _F32:
    """Degrade a sharp (H, W) image; bit for bit ``dgmn degrade ... --out x.npy``."""

class Renderer:
    """A renderer planned once for ``params`` and ``shape``; ``render`` equals ``degrade``."""

    def __init__(
        self,
        params: _ParamsLike,
        shape: Tuple[int, int],
        model: Optional[str] = None,
        noise: str = "model",
        fixed_sigma: Optional[float] = None,
        motion: str = "line",
        wavelength_um: float = 0.55,
    ) -> None: ...
    def render(self, sharp: _Image, seed: Optional[int] = None) -> _F32: ...
    @property
    def params(self) -> Params: ...
    @property
    def shape(self) -> Tuple[int, int]: ...
    @property
    def model(self) -> str: ...

def metric(
    a: _Image,
    b: _Image,
    name: str = "ms-ssim",
    dists_weights: Optional[_Path] = None,
    distance: bool = False,
) -> float:
    """Score ``b`` against ``a`` as ``dgmn metric`` prints it."""

class FitResult:
    """The result of :func:`fit`."""

    @property
    def params(self) -> Params: ...
    @property
    def score(self) -> float: ...
    @property
    def report(self) -> Dict[str, Any]: ...
    @property
    def realism(self) -> Optional[Dict[str, Any]]: ...
    @property
    def settings(self) -> str: ...
    @property
    def ideal(self) -> _F32: ...
    @property
    def synthetic(self) -> _F32: ...

def fit(
    real: _Image,
    ideal: Optional[_Image] = None,
    *,
    settings: Union[None, _Path, Mapping[str, Any]] = None,
    dists_weights: Optional[_Path] = None,
    out: Optional[_Path] = None,
    **options: Any,
) -> FitResult:
    """Fit DGMN's parameters to ``real`` as ``dgmn fit`` does (options: the keys of fit.toml)."""

def analyze_frame(image: _Image, **options: Any) -> Dict[str, Any]:
    """The objects of a whole frame (objects, main, flight_deg, labels, ...)."""
    ...

def label_mask(mask: npt.NDArray[np.bool_]) -> Tuple[npt.NDArray[np.uint32], List[int]]:
    """8-connected components of a bool mask: (labels, areas)."""
    ...

def estimate_noise(
    image: _Image, mask: Optional[npt.NDArray[np.bool_]] = None, **options: Any
) -> Dict[str, Any]:
    """The noise level function of a photograph (sigma, a, b, bins, ...)."""

def realism(real: _Image, synthetic: _Image, **options: Any) -> Dict[str, Any]:
    """The realism report of ``synthetic`` against the photograph ``real``."""

def compare_dataset(
    photos: Union[_Path, Sequence[_Image]],
    dataset: Union[_Path, Sequence[_Image]],
    *,
    groups: Union[None, _Path, Mapping[str, str], Sequence[Optional[str]]] = None,
    **options: Any,
) -> Dict[str, Any]:
    """The dataset realism test of ``dgmn compare --dataset`` (the dict of dataset_realism.json).

    ``options``: crop_size, crops_per_frame, crop_placement ("centred" or "clear_of_nozzle"),
    samples, seed, folds, repeats, permutations, trees, floor_splits, logistic_c, feature_sets,
    classifiers, return_features.
    """

def read_image(path: _Path, channels: str = "gray") -> _F32:
    """Read an image as the CLI does: (H, W) gray, or (C, H, W) with ``channels="all"``."""

def write_image(path: _Path, image: _Image, bits: int = 16) -> None:
    """Write a gray image as the CLI does (.png, .tif, .npy), atomically."""

def list_images(root: _Path) -> List[str]:
    """The PNG, TIFF and JPEG files under ``root``, sorted, relative to it."""

class _SynthCore:
    def __init__(
        self,
        centres: Sequence[Tuple[str, _ParamsLike]],
        count: int,
        seed: int,
        size: int,
        model: str,
        jitter: Optional[float],
        shapes: Sequence[str],
        ranges: _Ranges = None,
        px_per_um: Optional[float] = None,
        camera: Optional[_Path] = None,
        fit_dirs: Optional[Sequence[_Path]] = None,
    ) -> None: ...
    @staticmethod
    def from_dataset_toml(text: str) -> "_SynthCore": ...
    def __len__(self) -> int: ...
    def sample(self, index: int) -> Tuple[_F32, _F32]: ...
    def plan(self, index: int) -> Dict[str, Any]: ...
    def mask(self, index: int) -> npt.NDArray[np.bool_]: ...
    def dont_care(self, index: int) -> npt.NDArray[np.bool_]: ...
    def noise_free(self, index: int) -> _F32: ...
    def dataset_toml(self, bit_depth: int = 16) -> str: ...
    @property
    def size(self) -> int: ...
    def write(
        self,
        out: _Path,
        bit_depth: int = 16,
        png_compression: str = "auto",
        format: str = "png",
        shard_size: int = 1000,
        shard: Optional[Tuple[int, int]] = None,
        threads: Optional[int] = None,
    ) -> Dict[str, Any]: ...

class _FolderCore:
    def __init__(
        self,
        root: _Path,
        centres: Sequence[Tuple[str, _ParamsLike]],
        count: Optional[int],
        seed: int,
        size: int,
        model: str,
        jitter: float,
        crop: str,
        channels: str,
        ranges: _Ranges = None,
    ) -> None: ...
    def __len__(self) -> int: ...
    def sample(self, index: int) -> Tuple[_F32, _F32]: ...
    def plan(self, index: int) -> Dict[str, Any]: ...
    def sources(self) -> List[str]: ...
