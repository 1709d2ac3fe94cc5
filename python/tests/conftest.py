"""Shared fixtures of the Python package's tests (run by `make test` against the installed
wheel; `scripts/python-test.sh` builds and installs it)."""

import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
TINY_PUSH = ROOT / "tests" / "good" / "tiny_push.toml"


@pytest.fixture(scope="session")
def granular_bin():
    """The `granular` binary the same build made (the CLI side of the comparisons)."""
    path = pathlib.Path(os.environ.get("GRANULAR_BIN", ROOT / "target" / "release" / "granular"))
    assert path.exists(), f"{path}: the granular binary is missing: build it (cargo build --release)"
    return path


def cli(granular_bin, *args):
    """Runs the CLI; returns (exit code, stdout, stderr)."""
    p = subprocess.run([str(granular_bin), *map(str, args)], capture_output=True, text=True)
    return p.returncode, p.stdout, p.stderr
