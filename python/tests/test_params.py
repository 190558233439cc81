"""dgmn.Params: construction, files, dicts, pickling, validation messages."""

import pickle

import pytest

import dgmn
from dgmn import DgmnError, Params

FULL = dict(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5, kv=40.0, theta=80.0)


def test_fields_dict_and_defaults():
    p = Params(**FULL)
    assert p.to_dict() == FULL
    assert (p.na, p.kd, p.ks, p.gk, p.gs, p.kv, p.theta) == tuple(FULL.values())
    q = Params(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5)
    assert (q.kv, q.theta) == (0.0, 90.0)  # the params.toml defaults
    assert Params.from_dict(p.to_dict()) == p
    assert p.replace(kv=0.0).kv == 0.0 and p.replace(kv=0.0) != p
    assert repr(p) == "Params(na=0.1, kd=51, ks=0.5, gk=41, gs=2.5, kv=40.0, theta=80.0)"
    c = Params.centre()
    assert (c.kd, c.gk, c.theta) == (71, 71, 90.0)


def test_toml_round_trip_and_files(tmp_path, params_file):
    p = Params.load(params_file)
    assert p.kd == 51 and p.theta == 90.0
    assert Params.from_toml(p.to_toml()) == p
    out = tmp_path / "saved.toml"
    p.save(out)
    assert Params.load(str(out)) == p


def test_recorded_fields(tmp_path, params_file):
    text = params_file.read_text() + 'model = "m3"\nnoise_seed = 11\n\n[noise]\nkind = "poisson_gaussian"\na = 1e-4\nb = 2e-5\n'
    f = tmp_path / "fit.toml"
    f.write_text(text)
    p = Params.load(f)
    assert (p.model, p.noise_seed) == ("m3", 11)
    assert p.noise == {"kind": "poisson_gaussian", "a": 1e-4, "b": 2e-5}
    assert Params.from_toml(p.to_toml()) == p
    assert pickle.loads(pickle.dumps(p)) == p
    assert p != Params.load(params_file) and p.replace(kv=1.0).model == "m3"
    assert Params.load(params_file).model is None


def test_pickle_and_equality():
    p = Params(**FULL)
    assert pickle.loads(pickle.dumps(p)) == p
    assert Params(**FULL) == p


@pytest.mark.parametrize(
    "change, words",
    [
        (dict(kd=50), ["kd", "odd"]),
        (dict(kd=51.0), ["kd", "integer", "float"]),
        (dict(na=float("nan")), ["na", "finite"]),
        (dict(na=1.5), ["na", "NA <= 1"]),
        (dict(gs=-1.0), ["gs", "> 0"]),
        (dict(kv=-3.0), ["kv"]),
        (dict(ks="big"), ["ks", "number"]),
        (dict(wavelength=0.5), ["unknown parameter", "wavelength"]),
    ],
)
def test_bad_values_name_the_field(change, words):
    with pytest.raises(DgmnError) as e:
        Params(**{**FULL, **change})
    for w in words:
        assert w in str(e.value), str(e.value)
    assert isinstance(e.value, ValueError)


def test_missing_fields_and_bad_files(tmp_path):
    with pytest.raises(DgmnError, match="missing parameter"):
        Params(na=0.1)
    with pytest.raises(FileNotFoundError, match="nope.toml"):
        Params.load(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("na = 0.1\nkd = 52\nks = 0.5\ngk = 21\ngs = 1.0\n")
    with pytest.raises(DgmnError, match=r"bad.toml.*`kd` = 52 must be an odd"):
        Params.load(bad)
    bad.write_text("na = [1")
    with pytest.raises(DgmnError, match="bad.toml"):
        Params.load(bad)


def test_check_ranges():
    p = Params(**FULL)
    p.check_ranges()
    with pytest.raises(DgmnError, match="theta"):
        p.replace(theta=0.0).check_ranges()
    p.replace(theta=0.0).check_ranges(ranges={"theta": (-10, 10)})
    p.replace(theta=0.0).check_ranges(model="m1")  # no motion: theta not checked
    with pytest.raises(DgmnError, match="unknown range"):
        p.check_ranges(ranges={"lambda": (0, 1)})
    assert p.airy_radius_px() == pytest.approx(0.61 * 0.55 / (0.1 * 0.5), rel=1e-2)
