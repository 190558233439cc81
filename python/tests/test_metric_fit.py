"""dgmn.metric and dgmn.fit against the CLI."""

import json

import numpy as np
import pytest

import dgmn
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
    small = ["--agents", "6", "--iters", "3"]
    cli("fit", "--real", real, "--out", out, "--quiet", *small)
    want = Params.load(out / "params.toml")
    report = json.loads((out / "report.json").read_text())
    res = dgmn.fit(dgmn.read_image(real), agents=6, iters=3)
    assert res.params == want
    assert res.score == pytest.approx(report["score"], rel=1e-12)
    r = res.report
    assert r["evaluations"] == report["evaluations"] and r["ideal_derived"]
    assert r["metric"] == dgmn.DEFAULT_FIT_METRIC and len(r["history"]) == 3
    assert res.synthetic.shape == res.ideal.shape == (230, 230)
    # Deterministic, and the same with a given ideal.
    again = dgmn.fit(dgmn.read_image(real), res.ideal, agents=6, iters=3)
    assert again.params == res.params and not again.report["ideal_derived"]


def test_fit_errors():
    real = np.full((64, 64), 0.8, np.float32)
    real[20:40, 20:40] = 0.1
    with pytest.raises(DgmnError, match="algo"):
        dgmn.fit(real, real, algo="gradient-descent")
    with pytest.raises(DgmnError, match="same size"):
        dgmn.fit(real, real[:, :60])
    with pytest.raises(DgmnError, match="iterations"):
        dgmn.fit(real, real, iters=0)
    with pytest.raises(DgmnError, match="mode"):
        dgmn.fit(real, real, mode="fast")
    with pytest.raises(DgmnError, match="theta"):
        dgmn.fit(real, real, ranges={"theta": (10, -10)})
