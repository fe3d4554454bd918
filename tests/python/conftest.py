"""Shared paths for the Python package's tests (set by ctest; tests/python/CMakeLists.txt)."""
import os
import pathlib
import subprocess

import pytest

SOURCE = pathlib.Path(os.environ.get("KITE_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
KITE = os.environ.get("KITE_EXE", str(SOURCE / "build" / "kite"))


def run_kite(*args, check=True):
    """Runs the kite program; returns the completed process (text)."""
    p = subprocess.run([KITE, *map(str, args)], capture_output=True, text=True)
    if check and p.returncode != 0:
        raise AssertionError(f"kite {' '.join(map(str, args))}: exit {p.returncode}\n{p.stderr}")
    return p


def without_seconds(grid):
    """A grid document without its wall time, the one thing two runs do not share."""
    g = dict(grid)
    g["summary"] = {k: v for k, v in g["summary"].items() if k != "seconds"}
    return g


@pytest.fixture
def source():
    return SOURCE
