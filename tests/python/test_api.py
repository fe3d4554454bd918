"""The package's API: registry, baseline, results, grids as NumPy and pandas, optimisation."""
import json
import sys

import numpy as np
import pytest

import kitepower as kp
from conftest import SOURCE, run_kite


def test_parameters_are_the_registry():
    cli = json.loads(run_kite("params", "--json").stdout)
    reg = kp.parameters()
    assert list(reg) == [p["name"] for p in cli]
    for p in cli:
        q = reg[p["name"]]
        assert (q.unit, q.min, q.max, q.min_open, q.description) == (
            p["unit"], p["min"], p["max"], p["min_exclusive"], p["description"])
        assert q.default == p["default"]
    assert reg["V0"].range == "(0, 40]" and reg["alpha_asc"].unit == "deg"


def test_baseline_is_the_default_design():
    b = kp.baseline()
    assert b == kp.simulate().parameters
    assert b["WLOAD"] == 80 and b["alpha_asc"] == 20 and isinstance(b["paper_cycles"], int)
    assert kp.simulate(b).metrics == kp.simulate().metrics


def test_result_fields_and_trace():
    r = kp.simulate(V0=7, trace=True)
    assert r.ok and r.status == "converged" and r.message == ""
    assert r.parameters["V0"] == 7.0
    assert set(kp.metric_names()) >= {"power_W", "cp"} and "cp" in r.metrics
    t = r.trace
    assert all(isinstance(v, np.ndarray) and len(v) == len(t["t_s"]) for v in t.values())
    assert t["engaged"].dtype == bool and t["engaged"].any() and not t["engaged"].all()
    assert np.all(np.diff(t["t_s"]) >= 0)
    # One orbit: the cycle's duration is its period, and the arm swings within its metrics.
    assert t["t_s"][-1] - t["t_s"][0] == pytest.approx(r.metrics["period_s"], rel=1e-9)
    assert t["theta_deg"].max() == pytest.approx(r.metrics["arm_angle_max_deg"], abs=1e-6)
    assert kp.simulate(V0=7).trace is None


def test_polar_file(source):
    polar = source / "studies" / "polar" / "stall_example.csv"
    a = kp.simulate({"polar": str(polar), "alpha_asc": 16}, WLOAD=60)
    b = kp.simulate(polar=str(polar), alpha_asc=16, WLOAD=60)
    lin = kp.simulate(alpha_asc=16, WLOAD=60)
    assert a.ok and b.ok and lin.ok and a.metrics == b.metrics and a.metrics["cp"] != lin.metrics["cp"]
    assert a.parameters["polar"] == str(polar.resolve()) and "polar" not in lin.parameters
    cli = json.loads(run_kite("simulate", "--polar", polar, "--set", "alpha_asc=16", "--set", "WLOAD=60").stdout)
    assert cli["metrics"]["cp"] == a.metrics["cp"]
    with pytest.raises(kp.InputError, match="no_such.csv: cannot open the polar file"):
        kp.simulate(polar="no_such.csv")


def test_failed_run_is_a_status():
    r = kp.simulate(WLOAD=3000, trace=True)
    assert not r.ok and r.status == "no_oscillation" and r.message and r.trace is None and r.seed is None
    assert "cp" not in r.metrics


def test_warm_start_agrees_with_cold_start():
    a = kp.simulate(WLOAD=100)
    b = kp.simulate(WLOAD=104)
    w = kp.simulate(WLOAD=104, warm=a.seed)
    assert a.seed.shape == (43,) and w.ok
    assert w.metrics["cp"] == pytest.approx(b.metrics["cp"], rel=1e-6)
    assert w.metrics["rhs_evaluations"] < b.metrics["rhs_evaluations"]


def test_sweep_grid_order_records_and_arrays():
    g = kp.sweep_grid(base={"WCTR": 280}, axes={"WLOAD": np.linspace(20, 200, 4), "V0": [5, 6, 7]})
    assert len(g) == 12 and g.complete and g.varying == ["WLOAD", "V0"]
    assert g.parameter("V0").tolist() == [5, 6, 7] * 4  # the last axis innermost
    assert g.parameter("WLOAD").tolist() == [20, 20, 20, 80, 80, 80, 140, 140, 140, 200, 200, 200]
    assert all(p["parameters"]["WCTR"] == 280 for p in g)
    rec = g.to_records()
    assert rec.dtype.names == tuple(g.columns())
    assert rec["index"].tolist() == list(range(12))
    np.testing.assert_array_equal(rec["cp"], g.metric("cp"))
    assert np.isnan(g.metric("cp")[~g.ok]).all()
    one = kp.simulate(WCTR=280, WLOAD=80, V0=6)
    # Warm starts change the cost, and the answer only within the orbit tolerance; without
    # them a point is exactly the single evaluation.
    assert g[4]["metrics"]["cp"] == pytest.approx(one.metrics["cp"], rel=1e-8)
    cold = kp.sweep_grid(base={"WCTR": 280}, axes={"WLOAD": [80], "V0": [6]}, warm_start=False)
    assert cold[0]["metrics"] == one.metrics and cold[0]["status"] == rec["status"][4] == one.status


def test_polar_axis_column():
    polar = str(SOURCE / "studies" / "polar" / "stall_example.csv")
    # alpha_asc = 16 deg: at the baseline's 20 deg the stalled kite cannot lift the load.
    g = kp.sweep({"name": "p", "base": {"alpha_asc": 16},
                  "axes": [{"parameter": "polar", "values": [None, polar]},
                           {"parameter": "WLOAD", "values": [60, 70]}]})
    assert g.varying == ["polar", "WLOAD"]
    rec = g.to_records()
    assert rec.dtype.names == tuple(g.columns())
    assert rec["polar"].tolist() == ["", "", polar, polar]
    assert rec["WLOAD"].tolist() == [60.0, 70.0, 60.0, 70.0]
    # Both converge, and the stalled polar lowers cp at these loads.
    assert (rec["status"] == "converged").all()
    assert (rec["cp"][2:] < rec["cp"][:2]).all()


def test_to_pandas():
    pandas = pytest.importorskip("pandas")
    g = kp.sweep_grid(axes={"V0": [5, 6, 7]})
    df = g.to_pandas()
    assert isinstance(df, pandas.DataFrame) and list(df.index) == [0, 1, 2]
    assert df["cp"].tolist() == g.metric("cp").tolist()
    assert list(df.columns) == g.columns()[1:]


def test_to_pandas_without_pandas_says_how_to_install(monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    g = kp.sweep_grid(axes={"V0": [6]})
    with pytest.raises(ImportError, match="python3-pandas"):
        g.to_pandas()
    assert g.to_records()["V0"].tolist() == [6.0]


def test_optimize_dict_study():
    study = {"base": {"V0": 6}, "variables": [{"name": "WLOAD", "lower": 20, "upper": 180}],
             "objective": "cp", "constraints": ["tension_max_N <= 5000"],
             "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 30}, "seed": 1}
    r = kp.optimize(study, threads=1)
    assert r.success and set(r.x) == {"WLOAD"} and r.best["WLOAD"] == r.x["WLOAD"]
    assert r.objective == r.metrics["cp"] and r.objective >= r.baseline["metrics"]["cp"]
    assert r.margins["tension_max_N <= 5000"] == pytest.approx(5000 - r.metrics["tension_max_N"])
    h = r.history
    assert len(h["WLOAD"]) == len(h["objective"]) == r.nfev
    assert np.nanmax(h["objective"][h["feasible"]]) == r.objective
    assert kp.optimize(study, threads=2).document["history"] == r.document["history"]


def test_optimize_continuation():
    study = {"variables": [{"name": "WLOAD", "lower": 20, "upper": 300, "start": 80}], "objective": "cp",
             "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 20},
             "continuation": {"parameter": "V0", "values": [5, 6]}}
    r = kp.optimize(study)
    assert [s.value for s in r.steps] == [5, 6] and all(s.success for s in r.steps)
    assert r.steps[1].best["V0"] == 6


def test_docstrings():
    for f in (kp.parameters, kp.baseline, kp.simulate, kp.sweep, kp.sweep_grid, kp.optimize, kp.metric_names,
              kp.SimulationResult, kp.Grid, kp.OptimizeResult, kp.InputError, kp.Parameter,
              kp.Grid.to_records, kp.Grid.to_pandas):
        assert f.__doc__ and len(f.__doc__) > 40, f
    assert "overrides" in kp.simulate.__doc__ and "InputError" in kp.simulate.__doc__
    assert kp.InputError.__module__ == "kitepower" and issubclass(kp.InputError, ValueError)
