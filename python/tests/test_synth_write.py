"""dgmn.synth.write: the writer of `dgmn synth`, byte for byte."""

import pytest

from dgmn import DgmnError, Params
from dgmn.synth import Pairs, write

SETTINGS = dict(count=4, seed=7, size=48)


def _files(root):
    return sorted(p.relative_to(root).as_posix() for p in root.rglob("*") if p.is_file()
                  and not p.name.startswith(".lock"))


def test_write_is_dgmn_synth(cli, tmp_path, params_file):
    ref = tmp_path / "cli"
    cli("synth", "--params", params_file, "--count", 4, "--seed", 7, "--size", 48,
        "--quiet", "--out", ref)
    out = tmp_path / "py"
    summary = write(Pairs(Params.load(params_file), **SETTINGS), out)
    assert summary["samples"] == 4 and summary["written"] == 4 and summary["skipped"] == 0
    assert summary["manifest"] == str(out / "manifest.csv")
    names = _files(ref)
    assert "manifest.csv" in names and "sharp/000003.png" in names
    assert _files(out) == names
    for name in names:
        if name == "dataset.toml":
            continue  # names the parameter file's path, as --params does
        assert (out / name).read_bytes() == (ref / name).read_bytes(), name
    # A rerun keeps every sample.
    again = write(Pairs(Params.load(params_file), **SETTINGS), out)
    assert again["written"] == 0 and again["skipped"] == 4


def test_write_refuses_bad_settings_and_other_datasets(tmp_path, params_file):
    pairs = Pairs(Params.load(params_file), **SETTINGS)
    with pytest.raises(DgmnError, match="bit_depth=12"):
        write(pairs, tmp_path / "a", bit_depth=12)
    write(pairs, tmp_path / "b")
    other = Pairs(Params.load(params_file), count=4, seed=8, size=48)
    with pytest.raises(DgmnError, match="seed"):
        write(other, tmp_path / "b")


def test_ctrl_c_stops_a_write_keeps_what_it_finished_and_a_rerun_resumes(tmp_path, params_file):
    import os
    import signal
    import threading

    pairs = Pairs(Params.load(params_file), count=20000, seed=7, size=48)
    out = tmp_path / "d"
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt) as stopped:
            write(pairs, out, threads=1)
    finally:
        timer.cancel()
    kept = len(list((out / "degraded").glob("*.png")))
    assert 0 < kept < 20000, kept
    assert "rerun" in str(stopped.value), str(stopped.value)
    # No temporary left behind; the same call resumes and keeps every finished sample.
    assert not list(out.rglob("*.tmp")), list(out.rglob("*.tmp"))
    again = write(pairs, out)
    assert again["samples"] == 20000 and again["skipped"] >= kept, (again, kept)
    assert len(list((out / "degraded").glob("*.png"))) == 20000
