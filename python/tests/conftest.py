"""Shared fixtures: the repository, the `dgmn` CLI binary, parameter files."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]

PARAMS_TOML = """\
na = 0.0895
kd = 51
ks = 0.54
gk = 41
gs = 2.5
kv = 42.5
theta = 90.0
"""


def _find_cli() -> Path | None:
    env = os.environ.get("DGMN_BIN")
    if env:
        return Path(env)
    for profile in ("release", "debug"):
        p = REPO / "target" / profile / "dgmn"
        if p.is_file():
            return p
    found = shutil.which("dgmn")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    """Run the `dgmn` binary (DGMN_BIN, else target/release or target/debug).

    Under CI the binary must exist (.ci/run builds it); elsewhere the CLI
    identity tests skip visibly when it has not been built.
    """
    exe = _find_cli()
    if exe is None or not exe.is_file():
        msg = "the dgmn CLI is not built (cargo build --release -p dgmn-cli, or set DGMN_BIN)"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)

    def run(*args: str, cwd: Path | None = None) -> str:
        r = subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, cwd=cwd
        )
        if r.returncode != 0:
            raise AssertionError(f"dgmn {' '.join(map(str, args))} failed:\n{r.stderr}")
        return r.stdout

    return run


@pytest.fixture()
def params_file(tmp_path: Path) -> Path:
    p = tmp_path / "params.toml"
    p.write_text(PARAMS_TOML)
    return p


@pytest.fixture(scope="session")
def repo() -> Path:
    return REPO


def same(a, b) -> bool:
    """Byte-identical arrays (same dtype and shape). A plain bool, so that a failing assert
    does not make pytest diff two long byte strings."""
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()
