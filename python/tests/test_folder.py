"""dgmn.synth.DegradeFolder on a folder of PNG, JPEG and TIFF images the test writes."""

import multiprocessing as mp
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import dgmn
from conftest import same
from dgmn import DgmnError, Params
from dgmn.synth import DegradeFolder

sys.path.insert(0, str(Path(__file__).parent))
import _workers  # noqa: E402

P = Params(na=0.0895, kd=31, ks=0.54, gk=21, gs=2.0, kv=40.0, theta=90.0)


def texture(h, w, seed):
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:h, 0:w]
    base = 0.5 + 0.25 * np.sin(x / 7.0 + seed) * np.cos(y / 11.0)
    return np.clip(base + 0.1 * rng.random((h, w)), 0, 1)


@pytest.fixture()
def folder(tmp_path):
    root = tmp_path / "sharp"
    (root / "sub").mkdir(parents=True)
    rgb = np.stack([texture(120, 150, k) for k in range(3)], -1)
    Image.fromarray((rgb * 255).astype(np.uint8)).save(root / "b_photo.jpg", quality=95)
    g16 = (texture(100, 110, 7) * 65535).astype(np.uint16)
    Image.fromarray(g16).save(root / "a_gray16.png")
    Image.fromarray((rgb[:96, :100] * 255).astype(np.uint8)).save(root / "sub" / "c.tif")
    (root / "notes.txt").write_text("not an image")
    return root


def test_sources_items_and_crops(folder):
    ds = DegradeFolder(folder, P, size=64, seed=3)
    assert ds.sources == ["a_gray16.png", "b_photo.jpg", "sub/c.tif"]
    assert dgmn.list_images(folder) == ds.sources
    assert len(ds) == 3
    for i in range(6 if len(ds) >= 6 else len(ds)):
        d, s = ds[i]
        assert d.shape == s.shape == (1, 64, 64) and d.dtype == np.float32
        info = ds.info(i)
        assert info["source"] == ds.sources[i % 3]
        full = dgmn.read_image(folder / info["source"])
        t, l = info["top"], info["left"]
        assert np.array_equal(s[0], full[t:t + 64, l:l + 64])
        # The degradation is dgmn.degrade of the crop with the planned parameters
        # (equal up to float rounding: the dataset's FFT grid is planned for the
        # largest kernels of the dataset, degrade's for these).
        p = Params(**{k: info[k] for k in ["na", "kd", "ks", "gk", "gs", "kv", "theta"]})
        ref = dgmn.degrade(s[0], p, seed=info["noise_seed"])
        assert np.abs(ref - d[0]).max() < 2e-6
    big = DegradeFolder(folder, P, size=64, seed=3, count=30)
    corners = {(big.info(i)["top"], big.info(i)["left"]) for i in range(0, 30, 3)}
    assert len(corners) > 5  # random windows differ per item
    assert same(big[4][1], DegradeFolder(folder, P, size=64, seed=3, count=30)[4][1])
    c = DegradeFolder(folder, P, size=64, crop="center")
    assert (c.info(0)["top"], c.info(0)["left"]) == ((100 - 64) // 2, (110 - 64) // 2)


def test_channels(folder):
    gray = DegradeFolder(folder, P, size=48, seed=1, count=3, crop="center")
    rgb = DegradeFolder(folder, P, size=48, seed=1, count=3, crop="center", channels="all")
    d, s = rgb[1]  # the JPEG
    assert d.shape == s.shape == (3, 48, 48)
    planes = dgmn.read_image(folder / "b_photo.jpg", channels="all")
    t, l = rgb.info(1)["top"], rgb.info(1)["left"]
    assert np.array_equal(s, planes[:, t:t + 48, l:l + 48])
    assert not np.array_equal(d[1], d[2])
    # A gray source gives one plane in both modes, degraded identically.
    assert rgb[0][0].shape == (1, 48, 48)
    assert same(rgb[0][0], gray[0][0])
    # Gray mode converts colour by the CLI's rule (dgmn.read_image's).
    assert np.array_equal(gray[1][1][0], dgmn.read_image(folder / "b_photo.jpg")[t:t + 48, l:l + 48])


def test_worker_processes_agree(folder, tmp_path):
    ds = DegradeFolder(folder, P, size=48, seed=2, count=6)
    ctx = mp.get_context("spawn")
    pr = ctx.Process(target=_workers.draw, args=(ds, [1, 4], tmp_path / "w.npz"))
    pr.start()
    pr.join(120)
    assert pr.exitcode == 0
    w = np.load(tmp_path / "w.npz")
    for i in [1, 4]:
        assert same(w[f"d{i}"], ds[i][0])


def test_bad_folders(tmp_path, folder):
    with pytest.raises(FileNotFoundError, match="missing"):
        DegradeFolder(tmp_path / "missing", P)
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(DgmnError, match="no PNG, TIFF or JPEG"):
        DegradeFolder(empty, P)
    with pytest.raises(DgmnError, match=r"sub/c.tif is 96×100 pixels, smaller than the 97×97"):
        DegradeFolder(folder, P, size=97)
    (folder / "zz_broken.png").write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    with pytest.raises(DgmnError, match="zz_broken.png"):
        DegradeFolder(folder, P, size=48)
    (folder / "zz_broken.png").unlink()
    with pytest.raises(DgmnError, match="crop"):
        DegradeFolder(folder, P, size=48, crop="middle")
    with pytest.raises(DgmnError, match="channels"):
        DegradeFolder(folder, P, size=48, channels="bgr")
    ds = DegradeFolder(folder, P, size=48, count=3)
    Image.fromarray(np.zeros((50, 50), np.uint8)).save(folder / "a_gray16.png")  # changed under it
    with pytest.raises(DgmnError, match="did the folder change"):
        ds[0]


def test_twin_of_cli_sharp_dir(cli, tmp_path, folder, params_file):
    """DegradeFolder item i == sample i of `dgmn synth --sharp-dir` (up to 16-bit PNGs)."""
    from test_pairs import png16, quantise16

    out = tmp_path / "ds"
    cli("synth", "--params", params_file, "--sharp-dir", folder, "--count", 5, "--size", 64,
        "--seed", 9, "--quiet", "--out", out)
    ds = DegradeFolder(folder, Params.load(params_file), count=5, size=64, seed=9)
    rows = (out / "manifest.csv").read_text().splitlines()
    for i in range(5):
        d, s = ds[i]
        assert np.array_equal(quantise16(d[0]), png16(out / "degraded" / f"{i:06d}.png"))
        assert np.array_equal(quantise16(s[0]), png16(out / "sharp" / f"{i:06d}.png"))
        assert ds.info(i)["source"] in rows[i + 1]
