"""dgmn.degrade and dgmn.Renderer: identity with `dgmn degrade`, inputs, errors."""

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import dgmn
from conftest import same
from dgmn import DgmnError, Params


def ideal(n=96):
    y, x = np.mgrid[0:n, 0:n]
    img = np.full((n, n), 0.9, np.float32)
    img[(y - n / 2) ** 2 + (x - n / 2.5) ** 2 < (n / 5) ** 2] = 0.12
    return img


@pytest.mark.parametrize(
    "model, noise, seed",
    [("dgmn", "model", 7), ("m1", "model", 3), ("m2", "none", 0), ("m3", "model", 2**63 + 5)],
)
def test_identical_to_cli(cli, tmp_path, params_file, model, noise, seed):
    cli("ideal", "--shape", "tail", "--size", "96", "--out", tmp_path / "ideal.png")
    out = tmp_path / "x.npy"
    cli(
        "degrade", "--ideal", tmp_path / "ideal.png", "--params", params_file,
        "--model", model, "--noise", noise, "--seed", seed, "--out", out,
    )
    want = np.load(out)
    sharp = dgmn.read_image(tmp_path / "ideal.png")
    got = dgmn.degrade(sharp, Params.load(params_file), model=model, seed=seed, noise=noise)
    assert got.dtype == np.float32 and got.shape == want.shape
    assert same(got, want)
    r = dgmn.Renderer(Params.load(params_file), sharp.shape, model=model, noise=noise)
    assert same(r.render(sharp, seed=seed), want)


def test_recorded_texture_is_applied_like_the_cli(cli, tmp_path, params_file):
    """A params.toml with a JPEG texture (what a fit of a JPEG photograph writes): the Python
    degrade codes with it as `dgmn degrade` does, and `noise="none"` leaves it out."""
    table = ", ".join(str(v) for v in [16, 11, 10, 16, 24, 40, 51, 61] * 8)
    coded = tmp_path / "coded.toml"
    coded.write_text(
        params_file.read_text()
        + f'\n[texture]\nkind = "jpeg"\ntable = [{table}]\ngrid_offset = [0, 0]\n'
    )
    dgmn.write_image(tmp_path / "i.npy", ideal())
    out = tmp_path / "c.npy"
    cli("degrade", "--ideal", tmp_path / "i.npy", "--params", coded, "--seed", 3, "--out", out)
    want = np.load(out)
    got = dgmn.degrade(ideal(), Params.load(coded), seed=3)
    assert same(got, want)
    # Coded: 8-bit levels; the same file without its texture is not.
    assert np.all(np.abs(got * 255 - np.round(got * 255)) < 1e-3)
    white = dgmn.degrade(ideal(), Params.load(params_file), seed=3)
    assert np.any(np.abs(white * 255 - np.round(white * 255)) > 1e-2)
    assert same(
        dgmn.degrade(ideal(), Params.load(coded), noise="none"),
        dgmn.degrade(ideal(), Params.load(params_file), noise="none"),
    )


def test_cli_options_motion_wavelength_sigma(cli, tmp_path, params_file):
    img = ideal(64)
    dgmn.write_image(tmp_path / "i.npy", img)
    out = tmp_path / "y.npy"
    cli(
        "degrade", "--ideal", tmp_path / "i.npy", "--params", params_file, "--model", "m2",
        "--motion", "literal", "--wavelength", "0.45", "--fixed-sigma", "0.01",
        "--seed", "4", "--out", out,
    )
    got = dgmn.degrade(
        img, Params.load(params_file), model="m2", seed=4, motion="literal",
        wavelength_um=0.45, fixed_sigma=0.01,
    )
    assert same(got, np.load(out))


def test_renderer_matches_degrade_for_many_images_and_threads():
    p = Params(na=0.1, kd=31, ks=0.5, gk=21, gs=2.0, kv=12.0, theta=45.0)
    imgs = [np.roll(ideal(80), k, axis=1) for k in range(6)]
    want = [dgmn.degrade(im, p, seed=k) for k, im in enumerate(imgs)]
    r = dgmn.Renderer(p, (80, 80))
    assert r.shape == (80, 80) and r.model == "dgmn" and r.params == p
    for k, im in enumerate(imgs):
        assert same(r.render(im, seed=k), want[k])
    with ThreadPoolExecutor(4) as ex:
        got = list(ex.map(lambda k: r.render(imgs[k], seed=k), range(6)))
    assert all(same(g, w) for g, w in zip(got, want))
    assert not np.array_equal(want[0], dgmn.degrade(imgs[0], p, seed=1))


def test_inputs_strided_and_integer_dtypes():
    p = Params.centre()
    big = ideal(192)
    view = big[::2, ::2]  # non-contiguous float32: borrowed as it is
    assert not view.flags["C_CONTIGUOUS"]
    a = dgmn.degrade(view, p, seed=1)
    b = dgmn.degrade(np.ascontiguousarray(view), p, seed=1)
    assert same(a, b)
    u16 = np.round(view * 65535).astype(np.uint16)
    assert same(
        dgmn.degrade(u16, p, seed=1),
        dgmn.degrade((u16 / np.float32(65535)).astype(np.float32), p, seed=1),
    )
    assert same(dgmn.degrade(view.astype(np.float64), p, seed=1), a)
    u8 = np.round(view * 255).astype(np.uint8)
    assert dgmn.degrade(u8, p, seed=1).shape == (96, 96)
    # A dict of fields works like a Params.
    assert same(dgmn.degrade(view, p.to_dict(), seed=1), a)


def test_gil_is_released_during_render():
    """A Python thread runs *while* one long render call runs: its timestamps fall inside the
    call's window and cover most of it. (Ticks between calls, which a held GIL would also
    allow, do not count.)"""
    p = Params.centre()
    img = ideal(1024)
    r = dgmn.Renderer(p, img.shape)
    r.render(img, seed=0)  # plans and buffers made before the measured call
    stamps = []
    stop = threading.Event()
    started = threading.Event()

    def count():
        started.set()
        while not stop.is_set():
            stamps.append(time.perf_counter_ns())

    t = threading.Thread(target=count)
    t.start()
    try:
        started.wait()
        time.sleep(0.01)
        t0 = time.perf_counter_ns()
        r.render(img, seed=1)
        t1 = time.perf_counter_ns()
    finally:
        stop.set()
        t.join()
    window = t1 - t0
    inside = [s for s in stamps if t0 < s < t1]
    assert window > 10_000_000, f"the call took only {window / 1e6:.1f} ms: too short to tell"
    assert len(inside) >= 100, f"{len(inside)} ticks during a {window / 1e6:.0f} ms call"
    # The ticks cover the call: with the GIL held they could only bunch at its edges.
    gaps = [b - a for a, b in zip([t0] + inside, inside + [t1])]
    assert max(gaps) < window / 2, f"a gap of {max(gaps) / 1e6:.0f} ms in {window / 1e6:.0f} ms"


@pytest.mark.parametrize(
    "arr, words",
    [
        ([[0.5, 0.5]], ["numpy array", "list"]),
        (np.zeros((1, 32, 32), np.float32), ["2-D", "(1, 32, 32)", "sharp[0]"]),
        (np.zeros((0, 5), np.float32), ["empty"]),
        (np.zeros((32, 32), np.int32), ["dtype int32", "float32"]),
    ],
)
def test_bad_images(arr, words):
    with pytest.raises(DgmnError) as e:
        dgmn.degrade(arr, Params.centre())
    for w in words:
        assert w in str(e.value)


def test_bad_settings_and_values():
    p, img = Params.centre(), ideal(64)
    nan = img.copy()
    nan[3, 4] = np.nan
    with pytest.raises(DgmnError, match="finite"):
        dgmn.degrade(nan, p)
    with pytest.raises(DgmnError, match="m9"):
        dgmn.degrade(img, p, model="m9")
    with pytest.raises(DgmnError, match="noise"):
        dgmn.degrade(img, p, noise="loud")
    with pytest.raises(DgmnError, match="wavelength"):
        dgmn.degrade(img, p, wavelength_um=-1.0)
    with pytest.raises(DgmnError, match="motion"):
        dgmn.degrade(img, p, motion="zigzag")
    with pytest.raises(DgmnError, match="seed=-1"):
        dgmn.degrade(img, p, seed=-1)
    with pytest.raises(DgmnError, match="params must be"):
        dgmn.degrade(img, "na=0.1")
    r = dgmn.Renderer(p, (64, 64))
    with pytest.raises(DgmnError, match="made for 64×64"):
        r.render(ideal(80))
    with pytest.raises(DgmnError, match="shape"):
        dgmn.Renderer(p, (0, 10))


def test_read_write_images(tmp_path):
    img = ideal(40)
    for name in ["a.png", "a.tif", "a.npy"]:
        dgmn.write_image(tmp_path / name, img)
        back = dgmn.read_image(tmp_path / name)
        tol = 0 if name.endswith("npy") else 0.5 / 65535 + 1e-7
        assert back.shape == img.shape and np.abs(back - img).max() <= tol
    assert dgmn.read_image(tmp_path / "a.png", channels="all").shape == (1, 40, 40)
    with pytest.raises(FileNotFoundError, match="missing.png"):
        dgmn.read_image(tmp_path / "missing.png")
    (tmp_path / "junk.png").write_bytes(b"not a png")
    with pytest.raises(DgmnError, match="junk.png"):
        dgmn.read_image(tmp_path / "junk.png")
    with pytest.raises(DgmnError, match="bits"):
        dgmn.write_image(tmp_path / "b.png", img, bits=12)
    with pytest.raises(DgmnError, match="extension"):
        dgmn.write_image(tmp_path / "b.jpg", img)


def test_arguments_and_inputs_are_named():
    """Issue 24: the argument named for negative integers, byte order converted, huge values
    refused (never NaN), a directory called one."""
    p = Params.centre()
    img = ideal(48)
    with pytest.raises(DgmnError, match=r"seed=-1 is out of range"):
        dgmn.degrade(img, p, seed=-1)
    with pytest.raises(DgmnError, match=r"shape \(-5, 10\)"):
        dgmn.Renderer(p, (-5, 10))
    with pytest.raises(DgmnError, match=r"seed=-3"):
        dgmn.Renderer(p, img.shape).render(img, seed=-3)
    # Big-endian float32 (and float64) arrays are converted, with the same result.
    want = dgmn.degrade(img, p, seed=1)
    assert same(dgmn.degrade(img.astype(">f4"), p, seed=1), want)
    assert same(dgmn.degrade(img.astype(">f8"), p, seed=1), want)
    # Finite but huge values are refused naming the first one, never NaN out.
    huge = img.copy()
    huge[2, 3] = 3e38
    with pytest.raises(DgmnError, match=r"value 3.000e38 at \[2, 3\] is outside"):
        dgmn.degrade(huge, p, seed=1)


def test_read_image_of_a_directory(tmp_path):
    with pytest.raises(DgmnError, match="is a directory"):
        dgmn.read_image(tmp_path)
