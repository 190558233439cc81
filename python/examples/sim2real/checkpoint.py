"""Finished trainings of the sim2real study, kept so that an interrupted study loses none of them.

Each (source, seed) training is written, once its scores on every test frame are measured, to
``OUT/trainings/<source>-seed<seed>.npz``: its key (every setting and input that decides the
result), its record (training log, pair-bank description, per-frame scores) and, for the
figure, its output tiles. The file is written to a temporary name in the same folder, synced
and renamed, so an interruption leaves either the whole file or none. A rerun with the same key
takes the record instead of training again; a file whose key differs (other settings, another
camera model, other test frames, edited code) or that cannot be read is trained again, and the
reason is said. numpy only: the helpers are tested without PyTorch.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from typing import Any, Dict, List, Optional, Sequence, Tuple

import numpy as np

#: Bumped when the record's layout changes.
VERSION = 1

Tiles = List[List[np.ndarray]]


def digest(parts: Sequence[bytes]) -> str:
    """SHA-256 of the parts, each length-prefixed (so ``[b"ab", b"c"]`` and ``[b"a", b"bc"]``
    differ)."""
    h = hashlib.sha256()
    for p in parts:
        h.update(len(p).to_bytes(8, "little"))
        h.update(p)
    return h.hexdigest()


def file_digest(paths: Sequence[str]) -> str:
    """:func:`digest` of the files' contents, in the given order."""
    parts = []
    for p in paths:
        with open(p, "rb") as f:
            parts.append(f.read())
    return digest(parts)


def path_of(out: str, source: str, seed: int) -> str:
    """Where the training of ``source`` with ``seed`` is kept."""
    return os.path.join(out, "trainings", f"{source}-seed{seed}.npz")


def _json_bytes(v: Any) -> np.ndarray:
    return np.frombuffer(json.dumps(v, sort_keys=True).encode("utf-8"), dtype=np.uint8)


def save(path: str, key: Dict[str, Any], record: Dict[str, Any], tiles: Optional[Tiles] = None) -> None:
    """Writes the training atomically (temporary file, fsync, rename)."""
    folder = os.path.dirname(path) or "."
    os.makedirs(folder, exist_ok=True)
    arrays: Dict[str, np.ndarray] = {"key": _json_bytes(key), "record": _json_bytes(record)}
    for i, row in enumerate(tiles or []):
        for j, tile in enumerate(row):
            arrays[f"tile_{i}_{j}"] = np.asarray(tile)
    fd, tmp = tempfile.mkstemp(dir=folder, prefix=".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.remove(tmp)
        raise


def load(path: str, key: Dict[str, Any]) -> Tuple[Optional[Tuple[Dict[str, Any], Tiles]], str]:
    """``((record, tiles), "")`` when ``path`` holds a training of exactly ``key``; otherwise
    ``(None, reason)``: ``"none kept"``, ``"settings differ: …"`` or ``"unreadable: …"``."""
    if not os.path.exists(path):
        return None, "none kept"
    try:
        with np.load(path, allow_pickle=False) as z:
            kept = json.loads(z["key"].tobytes().decode("utf-8"))
            if kept != json.loads(json.dumps(key, sort_keys=True)):
                diff = sorted(k for k in set(kept) | set(key) if kept.get(k) != key.get(k))
                return None, "settings differ: " + ", ".join(diff)
            record = json.loads(z["record"].tobytes().decode("utf-8"))
            cells = sorted(
                (tuple(int(x) for x in n.split("_")[1:]), n) for n in z.files if n.startswith("tile_")
            )
            tiles: Tiles = []
            for (i, _j), n in cells:
                while len(tiles) <= i:
                    tiles.append([])
                tiles[i].append(z[n])
    except (OSError, ValueError, KeyError, UnicodeDecodeError, EOFError, zipfile.BadZipFile) as e:
        return None, f"unreadable: {e}"
    return (record, tiles), ""
