"""dgmn.metric and dgmn.fit against the CLI."""

import json

import numpy as np
import pytest

import dgmn
from conftest import same
from dgmn import DgmnError, Params


def pair(tmp_path):
    rng = np.random.default_rng(0)
    a = np.clip(0.5 + 0.3 * np.sin(np.arange(64)[:, None] / 5.0) + 0.05 * rng.standard_normal((64, 64)), 0, 1).astype(np.float32)
    b = np.clip(0.9 * a + 0.05, 0, 1).astype(np.float32)
    dgmn.write_image(tmp_path / "a.png", a)
    dgmn.write_image(tmp_path / "b.png", b)
    return dgmn.read_image(tmp_path / "a.png"), dgmn.read_image(tmp_path / "b.png")


@pytest.mark.parametrize("name", [None, "ssim", "ms-ssim", "sdists"])
def test_metric_matches_cli(cli, tmp_path, name):
    a, b = pair(tmp_path)
    args = ["metric", "--json", tmp_path / "a.png", tmp_path / "b.png"]
    if name:
        args[1:1] = ["--metric", name]
    want = json.loads(cli(*args))
    got = dgmn.metric(a, b) if name is None else dgmn.metric(a, b, name)
    assert got == want["value"]
    if name is None:
        assert want["metric"] == dgmn.DEFAULT_FIT_METRIC
    d = dgmn.metric(a, b, name or dgmn.DEFAULT_FIT_METRIC, distance=True)
    assert d == pytest.approx(1 - got if want["orientation"] == "similarity" else got)


def test_metric_errors():
    a = np.zeros((40, 40), np.float32)
    with pytest.raises(DgmnError, match="sizes differ"):
        dgmn.metric(a, np.zeros((40, 39), np.float32), "ssim")
    with pytest.raises(DgmnError, match="export_dists_weights.py"):
        dgmn.metric(a, a, "dists")
    with pytest.raises(DgmnError, match="unknown metric"):
        dgmn.metric(a, a, "psnr")
    assert dgmn.metric(a + 0.5, a + 0.5, "ssim") == pytest.approx(1.0)


def test_fit_matches_cli(cli, tmp_path, repo):
    real = repo / "fixtures" / "droplets" / "X1.png"
    out = tmp_path / "fit"
    cli("fit", "--real", real, "--out", out, "--quiet", "--agents", "6", "--iters", "3")
    want = Params.load(out / "params.toml")
    report = json.loads((out / "report.json").read_text())
    res = dgmn.fit(dgmn.read_image(real), agents=6, iters=3, out=tmp_path / "py")
    # The whole parameter file: parameters, model, measured noise, noise seed, ranges.
    assert res.params == want
    assert res.params.model == "dgmn" and res.params.noise is not None
    assert res.score == report["score"]
    r = res.report
    assert r["evaluations"] == report["evaluations"] and r["params"] == report["params"]
    assert r["settings"]["metric"] == dgmn.DEFAULT_FIT_METRIC
    assert res.synthetic.shape == res.ideal.shape == (230, 230)
    assert res.realism is None or "noise_ratio" in res.realism
    assert (tmp_path / "py" / "params.toml").is_file() and (tmp_path / "py" / "report.json").is_file()
    assert Params.load(tmp_path / "py" / "params.toml") == want
    # The images too: the same files, byte for byte, and the arrays they quantise.
    for name in ("synthetic.png", "ideal.png"):
        assert (tmp_path / "py" / name).read_bytes() == (out / name).read_bytes(), name
    for arr, name in ((res.synthetic, "synthetic.png"), (res.ideal, "ideal.png")):
        png = dgmn.read_image(out / name)
        assert png.shape == arr.shape
        assert np.abs(np.clip(arr, 0, 1) - png).max() <= 0.5 / 255 + 1e-6, name
    # degrade with the fit's file reproduces its synthetic image bit for bit (the recorded
    # ranges plan the same FFT grid), and equals `dgmn degrade --params params.toml` (model,
    # noise, seed and ranges from the file).
    assert same(dgmn.degrade(res.ideal, res.params), res.synthetic)
    assert same(dgmn.Renderer(res.params, res.ideal.shape).render(res.ideal), res.synthetic)
    cli("degrade", "--ideal", out / "ideal.png", "--params", out / "params.toml", "--out", tmp_path / "d.npy")
    got = dgmn.degrade(dgmn.read_image(out / "ideal.png"), want)
    assert same(got, np.load(tmp_path / "d.npy"))
    # Deterministic; settings round-trip.
    twice = dgmn.fit(dgmn.read_image(real), settings={"agents": 6, "iters": 3})
    assert twice.params == res.params
    assert "agents = 6" in res.settings


def test_fit_errors(repo):
    real = dgmn.read_image(repo / "fixtures" / "droplets" / "X1.png")
    with pytest.raises(DgmnError, match="gradient-descent"):
        dgmn.fit(real, algo="gradient-descent", iters=1)
    with pytest.raises(DgmnError, match="unknown field"):
        dgmn.fit(real, agentz=3)
    with pytest.raises(DgmnError, match="iter"):
        dgmn.fit(real, iters=0)
    with pytest.raises(DgmnError, match="mode"):
        dgmn.fit(real, mode="fast", iters=1)
    with pytest.raises(DgmnError):
        dgmn.fit(real, real[:, :200], iters=1)
    with pytest.raises(FileNotFoundError):
        dgmn.fit(real, ranges="no/such/ranges.toml")


def test_noise_estimator_and_realism(repo):
    rng = np.random.default_rng(1)
    y, x = np.mgrid[0:200, 0:200]
    clean = (0.3 + 0.5 * x / 200.0).astype(np.float32)
    noisy = np.clip(clean + 0.02 * rng.standard_normal(clean.shape), 0, 1).astype(np.float32)
    est = dgmn.estimate_noise(noisy)
    assert est["sigma"] == pytest.approx(0.02, rel=0.15)
    assert abs(est["lag1_correlation"]) < 0.1 and est["samples"] > 1000
    assert est["bins"] and set(est["bins"][0]) == {"intensity", "sigma", "count"}
    with pytest.raises(DgmnError, match="unknown noise option"):
        dgmn.estimate_noise(noisy, bogus=1)
    with pytest.raises(DgmnError, match="mask"):
        dgmn.estimate_noise(noisy, mask=np.ones((200, 200), np.float32))
    half = np.zeros((200, 200), bool)
    half[:, :100] = True
    assert dgmn.estimate_noise(noisy, mask=half)["samples"] < est["samples"]
    real = dgmn.read_image(repo / "fixtures" / "droplets" / "X1.png")
    rep = dgmn.realism(real, real)
    assert rep["noise_ratio"] == pytest.approx(1.0) and rep["edge_width_ratio"] == pytest.approx(1.0)
    assert rep["lowpass_error"] == pytest.approx(0.0, abs=1e-9)
    # Against images that differ in known ways (the identity above only checks the plumbing):
    # the photograph's own noise added once more (σ × √2), and a 5×5 box blur (less noise, a
    # structure error; edges no sharper: X1's edges are already several pixels wide, so a
    # 5×5 box widens them by under 1 %, measured).
    sigma = dgmn.estimate_noise(real)["sigma"]
    noisier = (real + sigma * rng.standard_normal(real.shape)).astype(np.float32)
    rep = dgmn.realism(real, noisier)
    assert rep["noise_ratio"] == pytest.approx(np.sqrt(2.0), rel=0.15), rep["noise_ratio"]
    assert rep["edge_width_ratio"] == pytest.approx(1.0, abs=0.15), rep["edge_width_ratio"]
    pad = np.pad(real, 2, mode="edge")
    blurred = sum(pad[i : i + real.shape[0], j : j + real.shape[1]] for i in range(5) for j in range(5))
    blurred = (blurred / 25.0).astype(np.float32)
    rep = dgmn.realism(real, blurred)
    assert rep["edge_width_ratio"] >= 1.0, rep["edge_width_ratio"]
    assert rep["noise_ratio"] < 0.5, rep["noise_ratio"]
    assert rep["lowpass_error"] > 0.0
    with pytest.raises(DgmnError):
        dgmn.realism(real, real[:, :100])
