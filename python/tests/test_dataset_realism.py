"""dgmn.compare_dataset (the dataset realism test of `dgmn compare --dataset`) on small synthetic
sets made with numpy, against the CLI, and cross-checked with scikit-learn when it is there."""

import json
import sys

import numpy as np
import pytest

import dgmn
from dgmn import DgmnError
from dgmn.dataset_realism import cross_check, feature_table, sklearn_classifier_test

N = 96
QUICK = dict(permutations=9, repeats=2, trees=30, floor_splits=2)


def _smooth(a, sigma):
    """Gaussian smoothing (separable, reflect), enough for a correlated noise field."""
    r = int(3 * sigma + 0.5)
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma) ** 2)
    k /= k.sum()
    p = np.pad(a, r, mode="reflect")
    p = np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), 0, p)
    p = np.apply_along_axis(lambda v: np.convolve(v, k, mode="valid"), 1, p)
    return p, float(np.sqrt((k**2).sum() ** 2))


def droplet(seed, correlated=False, background=0.6):
    """A dark disc on a backlight, blurred, with white or correlated noise of σ = 0.02."""
    rng = np.random.default_rng(seed)
    y, x = np.mgrid[0:N, 0:N]
    cx, cy = N / 2 + rng.uniform(-3, 3, 2)
    r = rng.uniform(18, 24)
    img = np.where((x - cx) ** 2 + (y - cy) ** 2 <= r * r, 0.1, background).astype(np.float64)
    img, _ = _smooth(img, 1.2)
    noise = rng.standard_normal((N, N))
    if correlated:
        noise, l2 = _smooth(noise, 1.0)
        noise /= l2
    return np.clip(img + 0.02 * noise, 0, 1).astype(np.float32)


def sets(correlated):
    photos = [droplet(i) for i in range(16)]
    groups = [f"frame{i // 4}" for i in range(16)]
    samples = [droplet(100 + i, correlated=correlated) for i in range(16)]
    return photos, groups, samples


def test_arrays_tell_correlated_noise_apart():
    photos, groups, samples = sets(correlated=True)
    r = dgmn.compare_dataset(photos, samples, groups=groups, return_features=True, **QUICK)
    assert r["photos"]["groups"] == 4 and r["samples"]["groups"] == 16
    assert len(r["statistics"]) == 11 and len(r["tests"]) == 10
    by = {(t["feature_set"], t["classifier"]): t for t in r["tests"]}
    for clf in ("logistic", "forest"):
        assert by[("noise", clf)]["auc"] > 0.9
        assert by[("noise", clf)]["floor"] is not None
    lag1 = next(s for s in r["statistics"] if s["statistic"] == "noise_lag1")
    assert lag1["median_in_range"] is False
    x, y, g, names = feature_table(r, "noise")
    assert x.shape == (32, 8) and y.sum() == 16 and len(set(g[~y])) == 4
    assert names[0] == "photos[0]"


def test_same_generator_is_not_told_apart():
    photos, groups, _ = sets(correlated=False)
    samples = [droplet(200 + i) for i in range(16)]
    r = dgmn.compare_dataset(photos, samples, groups=groups, **QUICK)
    for s in r["statistics"]:
        assert s["median_in_range"] is not False, s
    by = {(t["feature_set"], t["classifier"]): t for t in r["tests"]}
    assert by[("noise", "logistic")]["auc"] < 0.8


def test_folders_match_the_cli(cli, tmp_path):
    photos, _, samples = sets(correlated=True)
    pdir, ds = tmp_path / "photos", tmp_path / "ds"
    (ds / "degraded").mkdir(parents=True)
    pdir.mkdir()
    for i, p in enumerate(photos[:12]):
        dgmn.write_image(pdir / f"p{i:02}.png", p, bits=8)
    for i, s in enumerate(samples[:12]):
        dgmn.write_image(ds / "degraded" / f"{i:06}.png", s, bits=8)
    (pdir / "broken.png").write_bytes(b"not a png")
    groups = tmp_path / "groups.tsv"
    groups.write_text("".join(f"p{i:02}.png\tframe{i // 3}\n" for i in range(12)))
    out = tmp_path / "out"
    cli("compare", "--dataset", pdir, ds, "--groups", groups, "--permutations", "5", "--out", out)
    want = json.loads((out / "dataset_realism.json").read_text())
    got = dgmn.compare_dataset(pdir, ds, groups=groups, permutations=5)
    assert got == want
    assert [s["name"] for s in got["skipped"]] == ["broken.png"]
    assert got["photos"]["groups"] == 4
    assert (out / "montage.png").is_file() and (out / "dataset_realism.md").is_file()


def test_bad_input_is_named():
    photos, groups, samples = sets(correlated=False)
    with pytest.raises(DgmnError, match="empty list"):
        dgmn.compare_dataset([], samples)
    odd = samples[:3] + [samples[3][:80, :90]]
    with pytest.raises(DgmnError, match=r"dataset\[3\].*90×80"):
        dgmn.compare_dataset(photos, odd, **QUICK)
    with pytest.raises(DgmnError, match="unknown dataset option `perms`"):
        dgmn.compare_dataset(photos, samples, perms=3)
    with pytest.raises(DgmnError, match="2 entries for 16 photos"):
        dgmn.compare_dataset(photos, samples, groups=["a", "b"])
    with pytest.raises(FileNotFoundError, match="nowhere"):
        dgmn.compare_dataset("/nowhere/photos", samples)
    flat = [np.full((N, N), 0.5, np.float32)] * 3
    with pytest.raises(DgmnError, match="no samples image holds a drop"):
        dgmn.compare_dataset(photos, flat, **QUICK)
    with pytest.raises(DgmnError, match="invalid dataset option `folds`"):
        dgmn.compare_dataset(photos, samples, folds=1)
    with pytest.raises(DgmnError, match="crop_placement.*clear_of_nozzle"):
        dgmn.compare_dataset(photos, samples, crop_placement="off")
    with pytest.raises(DgmnError, match="auc_pooling.*within_fold"):
        dgmn.compare_dataset(photos, samples, auc_pooling="mean")


def test_sklearn_cross_check():
    pytest.importorskip("sklearn", reason="scikit-learn is not installed (pip install 'dgmn[sklearn]')")
    photos, groups, samples = sets(correlated=True)
    r = dgmn.compare_dataset(
        photos, samples, groups=groups, return_features=True, feature_sets=["noise", "histogram"],
        **QUICK,
    )
    rows = cross_check(r)
    assert len(rows) == 4
    for row in rows:
        if row["feature_set"] == "noise":
            # Both tell the textures apart.
            assert row["auc"] > 0.9 and row["sklearn_auc"] > 0.9, row
        else:
            # Neither separates them by the histogram; they agree within the CV's spread.
            assert abs(row["auc"] - row["sklearn_auc"]) < 0.3, row
    x, y, g, _ = feature_table(r, "noise")
    with pytest.raises(ValueError, match="classifier"):
        sklearn_classifier_test(x, y, g, classifier="svm")
    with pytest.raises(ValueError, match="pooling"):
        sklearn_classifier_test(x, y, g, pooling="mean")
    # Both estimators run; the result records the Rust side's (within folds by default).
    assert r["options"]["auc_pooling"] == "within_fold"
    pooled = sklearn_classifier_test(x, y, g, pooling="pooled", n_splits=3, repeats=1)
    assert 0.0 <= pooled["auc"] <= 1.0 and pooled["folds"] == 3


def test_sklearn_missing_is_a_clear_message(monkeypatch):
    monkeypatch.setitem(sys.modules, "sklearn", None)
    with pytest.raises(ImportError, match=r"pip install 'dgmn\[sklearn\]'"):
        sklearn_classifier_test(np.zeros((4, 2)), [True, False, True, False], [0, 1, 2, 3])
