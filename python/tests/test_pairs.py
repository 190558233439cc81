"""dgmn.synth.Pairs: identity with `dgmn synth`, dataset semantics, processes."""

import csv
import multiprocessing as mp
import pickle
import sys
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import dgmn
from conftest import same
from dgmn import DgmnError, Params
from dgmn.synth import Pairs

sys.path.insert(0, str(__import__("pathlib").Path(__file__).parent))
import _workers  # noqa: E402

SETTINGS = dict(count=8, seed=5, size=64, jitter=0.1)


def quantise16(a):
    """dgmn-io's PNG quantisation, in float32 as it does it."""
    a = np.clip(a, 0, 1).astype(np.float32)
    return np.floor(a * np.float32(65535) + np.float32(0.5)).astype(np.uint16)


def png16(path):
    from PIL import Image

    return np.asarray(Image.open(path)).astype(np.uint16)


def test_items_are_the_cli_samples(cli, tmp_path, params_file):
    out = tmp_path / "ds"
    cli("synth", "--params", params_file, "--count", 8, "--seed", 5, "--size", 64,
        "--quiet", "--out", out)
    ds = Pairs(Params.load(params_file), **SETTINGS)
    assert len(ds) == 8
    with open(out / "manifest.csv") as f:
        rows = list(csv.DictReader(f))
    for i in range(8):
        d, s = ds[i]
        assert d.shape == s.shape == (1, 64, 64) and d.dtype == s.dtype == np.float32
        name = f"{i:06d}.png"
        assert np.array_equal(quantise16(d[0]), png16(out / "degraded" / name))
        assert np.array_equal(quantise16(s[0]), png16(out / "sharp" / name))
        info = ds.info(i)
        assert set(info) == set(rows[i])
        for k, v in rows[i].items():
            if v == "":
                assert info[k] is None, k
            elif isinstance(info[k], str):
                assert info[k] == v
            else:
                assert info[k] == type(info[k])(v), k
    # --index regenerates one sample alone, identically.
    one = tmp_path / "one"
    cli("synth", "--params", params_file, "--count", 8, "--seed", 5, "--size", 64,
        "--index", 6, "--out", one)
    assert np.array_equal(quantise16(ds[6][0][0]), png16(one / "degraded" / "000006.png"))
    # The same settings, by dataset.toml.
    tomllib = pytest.importorskip("tomllib")
    a = tomllib.loads((out / "dataset.toml").read_text())
    b = tomllib.loads(ds.dataset_toml())
    for t in (a, b):
        for c in t["config"]["centres"]:
            c.pop("name")
    assert a == b
    again = Pairs.from_dataset(out)
    assert same(again[3][0], ds[3][0])


def test_fits_directories(cli, tmp_path, params_file):
    fits = []
    for k, theta in enumerate([85.0, 95.0]):
        d = tmp_path / f"fit{k}"
        d.mkdir()
        Params.load(params_file).replace(theta=theta).save(d / "params.toml")
        fits.append(d)
    out = tmp_path / "ds"
    # Hand-written fit directories (only params.toml) hold no scene: the paper's droplets.
    cli("synth", "--fits", *fits, "--scene", "procedural", "--count", 6, "--size", 48,
        "--quiet", "--out", out)
    ds = Pairs(fits=fits, scene="procedural", count=6, size=48)
    assert {ds.info(i)["fit"] for i in range(6)} <= {0, 1}
    for i in range(6):
        assert np.array_equal(quantise16(ds[i][0][0]), png16(out / "degraded" / f"{i:06d}.png"))


def test_pairs_around_a_cli_fit_use_its_noise_and_ranges(cli, tmp_path, repo):
    fit = tmp_path / "fit"
    cli("fit", "--real", repo / "fixtures" / "droplets" / "X1.png", "--out", fit, "--quiet",
        "--agents", "6", "--iters", "2")
    out = tmp_path / "ds"
    cli("synth", "--fits", fit, "--count", 4, "--size", 64, "--quiet", "--out", out)
    ds = Pairs(fits=[fit], count=4, size=64)
    for i in range(4):
        assert np.array_equal(quantise16(ds[i][0][0]), png16(out / "degraded" / f"{i:06d}.png"))
    tomllib = pytest.importorskip("tomllib")
    a = tomllib.loads((out / "dataset.toml").read_text())
    b = tomllib.loads(ds.dataset_toml())
    for t in (a, b):
        for c in t["config"]["centres"]:
            c.pop("name")
    assert a == b
    # Another fit's params.toml over this one's: the mixed directory is refused, naming it.
    other = tmp_path / "other"
    cli("fit", "--real", repo / "fixtures" / "droplets" / "X3.png", "--out", other, "--quiet",
        "--agents", "6", "--iters", "2")
    (fit / "params.toml").write_bytes((other / "params.toml").read_bytes())
    for kwargs in (dict(), dict(scene="procedural")):
        with pytest.raises(DgmnError, match="mixes two fits"):
            Pairs(fits=[fit], count=4, size=64, **kwargs)


def test_dataset_semantics_and_determinism(params_file):
    p = Params.load(params_file)
    ds = Pairs(p, **SETTINGS)
    twin = Pairs(p, **SETTINGS)
    for i in range(8):
        assert same(ds[i][0], twin[i][0])
        assert same(ds[i][1], twin[i][1])
    assert same(ds[-1][0], ds[7][0])
    assert same(ds[np.int64(2)][1], ds[2][1])
    assert not same(ds[0][0], ds[1][0])
    other = Pairs(p, **{**SETTINGS, "seed": 6})
    assert not same(other[0][0], ds[0][0])
    # Out of order and from threads: the same bytes.
    with ThreadPoolExecutor(4) as ex:
        order = [7, 3, 0, 5, 1, 6, 2, 4]
        got = list(ex.map(lambda i: ds[i][0], order))
    assert all(same(g, ds[i][0]) for g, i in zip(got, order))
    with pytest.raises(IndexError):
        ds[8]
    with pytest.raises(IndexError):
        ds[-9]
    # The index as given and the length, not the wrapped-around value.
    with pytest.raises(IndexError, match=r"index -11 is out of range for a dataset of 8 items"):
        ds[-11]
    with pytest.raises(TypeError):
        ds[1.5]
    assert len(list(ds)) == 8  # the iteration protocol stops at the IndexError
    clone = pickle.loads(pickle.dumps(ds))
    assert same(clone[4][0], ds[4][0])


@pytest.mark.parametrize("method", ["fork", "spawn"])
def test_two_processes_with_disjoint_indices_equal_one(tmp_path, params_file, method):
    if method not in mp.get_all_start_methods():
        pytest.skip(f"start method {method} unavailable on this platform")
    ds = Pairs(Params.load(params_file), **SETTINGS)
    ds[0]  # the parent has a core: a forked child must not reuse it
    ctx = mp.get_context(method)
    parts = [list(range(0, 8, 2)), list(range(1, 8, 2))]
    procs = []
    for k, idx in enumerate(parts):
        pr = ctx.Process(target=_workers.draw, args=(ds, idx, tmp_path / f"w{k}.npz"))
        pr.start()
        procs.append(pr)
    for pr in procs:
        pr.join(120)
        assert pr.exitcode == 0
    _workers.draw(ds, range(8), tmp_path / "one.npz")
    one = np.load(tmp_path / "one.npz")
    for k in range(2):
        w = np.load(tmp_path / f"w{k}.npz")
        for key in w.files:
            assert same(w[key], one[key]), key


@pytest.mark.parametrize(
    "kwargs, words",
    [
        (dict(count=0), ["count"]),
        # Negative integers: a DgmnError naming the argument, not a bare OverflowError.
        (dict(count=-1), ["count=-1", "out of range"]),
        (dict(seed=-1), ["seed=-1", "out of range"]),
        (dict(seed=2**64), ["seed", "out of range"]),
        (dict(size=-5), ["size=-5"]),
        (dict(size=3), ["size"]),
        (dict(shapes=["round", "blob"]), ["blob"]),
        (dict(jitter=2.0), ["jitter"]),
        (dict(model="m7"), ["m7"]),
        (dict(ranges={"theta": (0, 10)}), ["theta", "ranges"]),
    ],
)
def test_bad_settings_raise_clear_errors(params_file, kwargs, words):
    with pytest.raises(DgmnError) as e:
        Pairs(Params.load(params_file), **{**SETTINGS, **kwargs})
    for w in words:
        assert w in str(e.value), str(e.value)


def test_bad_sources(tmp_path, params_file):
    p = Params.load(params_file)
    with pytest.raises(DgmnError, match="either params= or fits="):
        Pairs(p, fits=[tmp_path])
    with pytest.raises(DgmnError, match="no fits given"):
        Pairs()
    with pytest.raises(DgmnError, match="does not exist"):
        Pairs(fits=[tmp_path / "missing"])
    (tmp_path / "not_a_fit").mkdir()
    with pytest.raises(DgmnError, match="params.toml"):
        Pairs(fits=[tmp_path / "not_a_fit"])
    # kv = 0 lies outside Table 3's motion range: the message says to pass ranges.
    with pytest.raises(DgmnError, match="ranges"):
        Pairs(p.replace(kv=0.0))


def test_camera_pairs_are_the_cli_samples(cli, tmp_path, repo):
    """Pairs(camera=CAM) is `dgmn synth --camera CAM`, and Pairs(fits=...) with camera scenes
    is `dgmn synth --fits ...`: item i equals sample i."""
    photos = tmp_path / "photos"
    photos.mkdir()
    for name in ("X1", "X3"):
        (photos / f"{name}.png").write_bytes((repo / "fixtures" / "droplets" / f"{name}.png").read_bytes())
    cfg = tmp_path / "fit.toml"
    cfg.write_text("[fit]\nagents = 6\niters = 2\nrefine_ideal = false\n")
    cam = tmp_path / "cam"
    cli("camera", "--photos", photos, "--out", cam, "--config", cfg, "--quiet", "--samples", "2")
    assert (cam / "camera.toml").is_file() and (cam / "samples.png").is_file()
    out = tmp_path / "ds"
    cli("synth", "--camera", cam, "--count", 4, "--size", 96, "--quiet", "--out", out)
    ds = Pairs(camera=cam, count=4, size=96)
    assert all(ds.info(i)["shape"] == "camera" for i in range(4))
    for i in range(4):
        assert np.array_equal(quantise16(ds[i][0][0]), png16(out / "degraded" / f"{i:06d}.png"))
        assert np.array_equal(quantise16(ds[i][1][0]), png16(out / "sharp" / f"{i:06d}.png"))
    fits = [cam / "fits" / "X1", cam / "fits" / "X3"]
    out2 = tmp_path / "ds2"
    cli("synth", "--fits", *fits, "--count", 3, "--size", 96, "--quiet", "--out", out2)
    ds2 = Pairs(fits=fits, count=3, size=96)
    for i in range(3):
        assert np.array_equal(quantise16(ds2[i][0][0]), png16(out2 / "degraded" / f"{i:06d}.png"))
    # The scene masks: the drop's pixels, bright spot included (it is inside the drop's hull),
    # and nothing of the background.
    big = Pairs(camera=cam, count=4, size=256)
    for i in range(4):
        m = big.mask(i)
        sharp = big[i][1][0]
        assert m.shape == sharp.shape and m.dtype == bool
        bg = np.median(sharp[~m])
        assert 0.05 < m.mean() < 0.9
        assert (sharp[~m] > 0.5 * bg).mean() > 0.99  # background is not in the mask
        inside = sharp[m]
        assert (inside < 0.5 * bg).mean() > 0.5  # mostly dark drop pixels, the rest spot/rim
    with pytest.raises(DgmnError, match="camera.toml"):
        Pairs(camera=tmp_path / "photos", count=2)
    with pytest.raises(DgmnError, match="scene="):
        Pairs(camera=cam, scene="painted")
    # shapes= chooses procedural droplets: camera scenes refuse it instead of ignoring it.
    with pytest.raises(DgmnError, match="shapes= chooses procedural"):
        Pairs(fits=fits, count=3, size=96, shapes=["round"])
    assert Pairs(fits=fits, count=3, size=96, scene="procedural", shapes=["round"]).info(0)["shape"] == "round"


def test_procedural_masks_are_the_droplets_shape():
    """Pairs.mask of procedural scenes: below half-way between the background and the droplet
    level of the sharp image, the spot (if any) filled; shifts with the sample."""
    p = Params(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5, kv=40.0)
    ds = Pairs(p, count=6, size=128, seed=2)
    for i in range(6):
        m = ds.mask(i)
        sharp = ds[i][1][0]
        info = ds.info(i)
        mid = 0.5 * (info["background"] + info["droplet_level"])
        dark = sharp < mid
        # Every dark pixel is in the mask; the mask's extra pixels are the bright spot's.
        assert (dark & ~m).sum() <= 0.01 * dark.sum() + 4, i
        assert (m & ~dark).sum() <= 0.25 * m.sum(), i
    assert not np.array_equal(ds.mask(0), ds.mask(1))
    with pytest.raises(IndexError):
        ds.mask(6)


def test_noise_free_is_the_degraded_image_without_its_noise():
    p = Params(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5, kv=40.0)
    ds = Pairs(p, count=3, size=128, seed=4)
    for i in range(3):
        d, s = ds[i]
        nf = ds.noise_free(i)
        assert nf.shape == d.shape and nf.dtype == np.float32
        r = (d - nf)[0]
        # The residual is the noise: zero-mean, of the sample's noise level, and white-ish;
        # the noise-free image is as smooth as the blur makes it.
        assert abs(float(r.mean())) < 2e-3
        assert r.std() > 2e-3
        hp = lambda a: np.median(np.abs(np.diff(a[0], axis=1)))  # noqa: E731 (edges aside)
        assert hp(nf) < 0.3 * hp(d)
        assert not np.array_equal(nf, s)  # blurred, not the sharp image
    with pytest.raises(IndexError):
        ds.noise_free(3)
