"""dgmn: realistic synthetic droplet images for inkjet inspection.

The Python face of the DGMN toolkit (a Rust workspace). Everything numeric
runs in Rust (the extension module ``dgmn._dgmn``); this package only
arranges arguments. Arrays go in and out as numpy ``float32`` images with
values in [0, 1] (1 = bright backlit background).

* :class:`Params` -- DGMN parameters in physical units (``params.toml``).
* :func:`degrade` -- degrade a sharp image, bit for bit as ``dgmn degrade``.
* :class:`Renderer` -- the same, planned once for many images.
* :func:`metric` -- SSIM, MS-SSIM, DISTS, sdists as ``dgmn metric`` prints them.
* :func:`fit` -- fit DGMN's parameters to a photograph (the fit job of ``dgmn fit``).
* :func:`estimate_noise`, :func:`realism` -- the camera measurements: a photograph's noise
  level function, and the realism report of a synthetic image against a photograph.
* :func:`compare_dataset` -- the dataset realism test of ``dgmn compare --dataset``: could a
  dataset's images be told apart from a camera's photographs (statistics, classifiers with
  cross-validation grouped by source frame, the real-vs-real floor)?
  :mod:`dgmn.dataset_realism` cross-checks its classifiers with scikit-learn (optional;
  the module is not ``dgmn.realism``, which is the realism report function above).
* :mod:`dgmn.synth` -- map-style datasets for PyTorch: :class:`dgmn.synth.Pairs`
  (``dgmn synth`` on the fly) and :class:`dgmn.synth.DegradeFolder` (degraded
  crops of a folder of sharp photographs).
* :func:`analyze_frame`, :func:`label_mask` -- a whole frame's drops, ligaments, satellites and
  edge objects (as ``dgmn fit`` finds them), and connected components of a mask.
* :mod:`dgmn.eval` -- measures for checking a network on a camera's real frames without clean
  truth: the classic drop segmentation, mask scores, background noise left and method noise.
* :func:`read_image`, :func:`write_image`, :func:`list_images` -- the CLI's
  image files and rules.

Bad input raises :class:`DgmnError` (a ``ValueError``) with the Rust
library's message; missing files raise ``FileNotFoundError``.
"""

from ._dgmn import (
    DEFAULT_FIT_METRIC,
    METRIC_NAMES,
    DgmnError,
    FitResult,
    Params,
    Renderer,
    __version__,
    analyze_frame,
    compare_dataset,
    degrade,
    estimate_noise,
    fit,
    label_mask,
    list_images,
    metric,
    read_image,
    realism,
    write_image,
)
from . import dataset_realism, eval, synth

__all__ = [
    "DEFAULT_FIT_METRIC",
    "METRIC_NAMES",
    "DgmnError",
    "FitResult",
    "Params",
    "Renderer",
    "__version__",
    "analyze_frame",
    "compare_dataset",
    "dataset_realism",
    "degrade",
    "eval",
    "estimate_noise",
    "fit",
    "label_mask",
    "list_images",
    "metric",
    "read_image",
    "realism",
    "synth",
    "write_image",
]
