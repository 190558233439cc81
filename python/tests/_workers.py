"""Functions run in worker processes by the dataset tests (importable by spawn)."""

import numpy as np


def draw(ds, indices, out_path):
    """Render items `indices` of `ds` and save their bytes (as a DataLoader worker would)."""
    arrays = {}
    for i in indices:
        d, s = ds[i]
        arrays[f"d{i}"] = d
        arrays[f"s{i}"] = s
    np.savez(out_path, **arrays)
