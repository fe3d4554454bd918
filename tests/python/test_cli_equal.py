"""Python gives the kite program's numbers, bit for bit: simulate, sweep and optimize."""
import json

import pytest

import kitepower as kp
from conftest import SOURCE, run_kite, without_seconds

DESIGNS = [
    ({}, "orbit"),
    ({"V0": 7, "WLOAD": 120}, "orbit"),
    ({"AK": 30, "WK": 66, "alpha_asc": 18, "alpha_dsc": -18}, "orbit"),
    ({"V0": 5}, "paper"),
    ({"WLOAD": 150, "integrator": 2}, "converged"),
    ({"WLOAD": 3000}, "orbit"),  # held by a load the kite cannot lift: a failed status
    ({"V0": 6.5, "tAOA": 0}, "orbit"),
]


@pytest.mark.parametrize("values,method", DESIGNS)
def test_simulate_equals_cli(values, method):
    sets = [a for k, v in values.items() for a in ("--set", f"{k}={v}")]
    cli = json.loads(run_kite("simulate", *sets, "--method", method, "--quiet", check=False).stdout)
    r = kp.simulate(method=method, **values)
    assert r.status == cli["status"]
    assert r.message == cli.get("message", "")
    assert r.method == cli["method"]
    # json.loads reads nlohmann's shortest round-trip digits back to the same doubles.
    assert r.metrics == cli["metrics"]
    assert r.parameters == cli["parameters"]
    assert r.to_dict() == {k: v for k, v in cli.items() if k != "kite_version"}
    assert [type(v) for v in r.metrics.values()] == [type(v) for v in cli["metrics"].values()]


def test_parameter_file_and_overrides_equal_cli():
    base = SOURCE / "studies" / "paper" / "baseline.json"
    cli = json.loads(run_kite("simulate", base, "--set", "WCTR=250", "--quiet").stdout)
    r = kp.simulate(str(base), WCTR=250)
    assert r.metrics == cli["metrics"] and r.parameters == cli["parameters"]


def test_trace_equals_cli_csv(tmp_path):
    csv = tmp_path / "trace.csv"
    run_kite("simulate", "--set", "V0=7", "--trace", csv, "--quiet")
    header, *rows = csv.read_text().splitlines()
    r = kp.simulate(V0=7, trace=True)
    assert list(r.trace) == header.split(",")
    assert len(r.trace["t_s"]) == len(rows)
    last = rows[-1].split(",")
    # The CSV prints 10 significant digits.
    for name, text in zip(header.split(","), last):
        got = float(r.trace[name][-1])
        assert got == pytest.approx(float(text), rel=1e-9, abs=1e-12), name


def test_sweep_equals_cli(tmp_path):
    study = SOURCE / "studies" / "paper" / "fig07_wind_load.json"
    run_kite("sweep", study, "--output", tmp_path / "cli.json", "--quiet")
    g = kp.sweep(study, output=tmp_path / "py.json")
    cli = json.loads((tmp_path / "cli.json").read_text())
    py = json.loads((tmp_path / "py.json").read_text())
    assert without_seconds(py) == without_seconds(cli)
    assert without_seconds(g.document) == without_seconds(cli)
    assert (tmp_path / "py.csv").read_text() == (tmp_path / "cli.csv").read_text()
    assert not (tmp_path / "py.json.checkpoint").exists()
    assert [p["index"] for p in g.points] == list(range(len(cli["points"])))


def test_optimize_equals_cli(tmp_path):
    study = SOURCE / "studies" / "optimize" / "best_load.json"
    run_kite("optimize", study, "--output", tmp_path / "cli.json", "--quiet")
    cli = json.loads((tmp_path / "cli.json").read_text())
    r = kp.optimize(study)
    strip = lambda d: {k: v for k, v in d.items() if k != "seconds"}
    assert strip(r.document) == strip(cli)
    assert r.success and r.x == cli["best"]["variables"] and r.objective == cli["best"]["objective"]
    assert len(r.history["objective"]) == cli["evaluations"] == r.nfev
