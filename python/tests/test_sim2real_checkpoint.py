"""The sim2real study's kept trainings (python/examples/sim2real/checkpoint.py): numpy only."""

import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "examples", "sim2real"))
import checkpoint  # noqa: E402

KEY = {"source": "camera", "seed": 1, "steps": 600, "foreground": 1 / 3, "camera_model": "ab"}
RECORD = {
    "bank": {"pairs": 384, "mask_fraction": 0.06},
    "log": {"seed": 1, "loss": 0.01, "train_s": 88.0},
    "runs": [{"frame": "a.jpg", "iou": 0.97, "diameter_err_px": None, "flagged": True}],
}


def test_a_kept_training_comes_back_whole(tmp_path):
    path = checkpoint.path_of(str(tmp_path), "camera", 1)
    tiles = [[np.zeros((4, 5, 3), np.uint8), np.ones((4, 5, 3), np.uint8)], [np.full((2, 2, 3), 7, np.uint8)]]
    checkpoint.save(path, KEY, RECORD, tiles)
    assert os.listdir(os.path.dirname(path)) == ["camera-seed1.npz"]  # no temporary file left
    kept, why = checkpoint.load(path, dict(KEY))
    assert why == ""
    record, back = kept
    assert record == RECORD
    assert [len(r) for r in back] == [2, 1]
    assert all(np.array_equal(a, b) for ra, rb in zip(tiles, back) for a, b in zip(ra, rb))
    assert back[0][1].dtype == np.uint8
    # Without tiles (seeds other than 0).
    checkpoint.save(path, KEY, RECORD)
    assert checkpoint.load(path, KEY)[0][1] == []


def test_other_settings_or_a_broken_file_train_again(tmp_path):
    path = checkpoint.path_of(str(tmp_path), "camera", 1)
    assert checkpoint.load(path, KEY) == (None, "none kept")
    checkpoint.save(path, KEY, RECORD)
    kept, why = checkpoint.load(path, {**KEY, "steps": 150, "camera_model": "cd"})
    assert kept is None and why == "settings differ: camera_model, steps"
    kept, why = checkpoint.load(path, {**KEY, "extra": 1})
    assert kept is None and why == "settings differ: extra"
    # An interrupted write of another tool, or a truncated copy: read as unreadable, not as a result.
    data = open(path, "rb").read()
    with open(path, "wb") as f:
        f.write(data[: len(data) // 2])
    kept, why = checkpoint.load(path, KEY)
    assert kept is None and why.startswith("unreadable: ")
    with open(path, "wb") as f:
        f.write(b"not a zip at all")
    kept, why = checkpoint.load(path, KEY)
    assert kept is None and why.startswith("unreadable: ")


def test_the_digest_separates_its_parts(tmp_path):
    assert checkpoint.digest([b"ab", b"c"]) != checkpoint.digest([b"a", b"bc"])
    p = tmp_path / "camera.toml"
    p.write_bytes(b"[ranges]\n")
    d = checkpoint.file_digest([str(p)])
    assert d == checkpoint.digest([b"[ranges]\n"])
    p.write_bytes(b"[ranges]\nkv = 1\n")
    assert checkpoint.file_digest([str(p)]) != d
