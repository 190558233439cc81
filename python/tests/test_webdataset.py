"""`dgmn synth --format webdataset`: tar shards read back with Python's tarfile."""

import io
import json
import tarfile

import numpy as np
from PIL import Image

from dgmn import Params
from dgmn.synth import Pairs
from test_pairs import quantise16


def test_tar_shards_read_back(cli, tmp_path, params_file):
    out = tmp_path / "wds"
    cli("synth", "--params", params_file, "--count", 7, "--size", 48, "--seed", 2,
        "--format", "webdataset", "--shard-size", 3, "--quiet", "--out", out)
    ds = Pairs(Params.load(params_file), count=7, size=48, seed=2)
    shards = sorted(p.name for p in out.glob("shard-*.tar"))
    assert shards == ["shard-000000.tar", "shard-000001.tar", "shard-000002.tar"]
    seen = []
    for name in shards:
        with tarfile.open(out / name) as tar:
            members = tar.getmembers()
            assert all(m.isfile() and m.mtime == 0 and m.mode == 0o644 for m in members)
            by_key = {}
            for m in members:
                key, ext = m.name.split(".", 1)
                by_key.setdefault(key, {})[ext] = tar.extractfile(m).read()
        for key, parts in by_key.items():
            i = int(key)
            seen.append(i)
            assert set(parts) == {"sharp.png", "degraded.png", "json"}
            row = json.loads(parts["json"])
            info = ds.info(i)
            assert row == info
            d, s = ds[i]
            for arr, ext in [(d, "degraded.png"), (s, "sharp.png")]:
                png = np.asarray(Image.open(io.BytesIO(parts[ext]))).astype(np.uint16)
                assert np.array_equal(png, quantise16(arr[0])), (i, ext)
    assert seen == list(range(7))
