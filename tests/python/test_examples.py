"""The examples in examples/ run as a user would run them, and write what they say."""
import csv
import os
import subprocess
import sys

from conftest import SOURCE

EXAMPLES = SOURCE / "examples"


def run_example(name, *args, cwd):
    p = subprocess.run([sys.executable, str(EXAMPLES / name), *map(str, args)], cwd=cwd, capture_output=True,
                       text=True, env=os.environ, timeout=240)
    assert p.returncode == 0, f"{name}: exit {p.returncode}\n{p.stdout}\n{p.stderr}"
    return p.stdout


def test_fig07(tmp_path):
    run_example("fig07.py", tmp_path / "fig07.png", cwd=tmp_path)
    png = (tmp_path / "fig07.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000


def test_sweep_pandas(tmp_path):
    out = run_example("sweep_pandas.py", tmp_path / "frame.csv", cwd=tmp_path)
    assert "The best load for each wind speed and counterweight" in out
    rows = list(csv.DictReader((tmp_path / "frame.csv").open()))
    assert len(rows) == 3 * 3 * 19
    assert {r["V0"] for r in rows} == {"5.0", "6.0", "7.0"}
    assert sum(r["status"] == "converged" for r in rows) > 100


def test_optimize_design(tmp_path):
    out = run_example("optimize_design.py", cwd=tmp_path)
    assert "best: {'WLOAD'" in out and "margin" in out and "its orbit" in out
