"""Bad input raises kitepower.InputError (a ValueError) with the kite program's one-line message."""
import json

import pytest

import kitepower as kp
from conftest import SOURCE, run_kite


@pytest.mark.parametrize("kwargs,words", [
    ({"WLAOD": 80}, ["WLAOD", "did you mean 'WLOAD'"]),
    ({"v0": 6}, ["v0", "'V0'"]),
    ({"WLOAD": -1}, ["WLOAD = -1", "out of range", "[0, 100000] N"]),
    ({"V0": float("nan")}, ["V0", "finite"]),
    ({"paper_cycles": 2.5}, ["paper_cycles = 2.5", "whole number"]),
    ({"WLOAD": "heavy"}, ["WLOAD", "must be a number", "heavy"]),
    ({"theta_asc": 30}, ["theta_asc = 30", "below theta_dsc"]),
    ({"method": "orbt"}, ["orbt", "did you mean 'orbit'", "paper, converged, orbit"]),
    ({"warm": [1.0, 2.0]}, ["warm", "43"]),
])
def test_simulate_input_errors(kwargs, words):
    with pytest.raises(kp.InputError) as e:
        kp.simulate(**kwargs)
    assert isinstance(e.value, ValueError)
    text = str(e.value)
    assert "\n" not in text
    for w in words:
        assert w in text


def test_simulate_message_is_the_clis(tmp_path):
    f = tmp_path / "p.json"
    f.write_text('{"WLAOD": 90}')
    cli = run_kite("simulate", f, check=False)
    assert cli.returncode == 2
    with pytest.raises(kp.InputError) as e:
        kp.simulate(f)
    assert cli.stderr.strip() == f"kite simulate: {e.value}"


def test_sweep_message_is_the_clis(tmp_path):
    study = {"name": "bad", "axes": [{"parameter": "WLAOD", "values": [50, 60]}]}
    f = tmp_path / "bad.json"
    f.write_text(json.dumps(study))
    cli = run_kite("sweep", f, "--output", tmp_path / "g.json", check=False)
    assert cli.returncode == 2
    with pytest.raises(kp.InputError) as e:
        kp.sweep(f)
    assert cli.stderr.strip() == f"kite sweep: {e.value}"
    with pytest.raises(kp.InputError, match="WLAOD.*WLOAD"):
        kp.sweep(study)
    with pytest.raises(kp.InputError, match="WLAOD.*WLOAD"):
        kp.sweep_grid(axes={"WLAOD": [50]})


@pytest.mark.parametrize("call,words", [
    (lambda: kp.sweep_grid(axes={"V0": [5, 50]}), ["V0", "50", "(0, 40]"]),
    (lambda: kp.sweep_grid(axes={"V0": [5]}, method="fast"), ["fast"]),
    (lambda: kp.sweep_grid(axes={"V0": [5]}, threads=5000), ["threads", "5000", "1024"]),
    (lambda: kp.sweep_grid(axes={}), ["axes"]),
    (lambda: kp.sweep({"name": "x", "axes": [{"parameter": "V0", "values": [5]}]}, resume=True), ["resume", "output"]),
    (lambda: kp.sweep(42), ["sweep", "int"]),
    (lambda: kp.sweep("no/such/study.json"), ["no/such/study.json"]),
    (lambda: kp.sweep({"name": "x", "axes": [{"parameter": "V0", "valeus": [5]}]}), ["valeus"]),
])
def test_sweep_input_errors(call, words):
    with pytest.raises(kp.InputError) as e:
        call()
    for w in words:
        assert w in str(e.value)


def test_optimize_message_is_the_clis(tmp_path):
    study = {"variables": [{"name": "WLOAD", "lower": 20, "upper": 180}], "objective": "cp",
             "constraints": ["tension_mx_N <= 5000"], "local": {"algorithm": "LN_BOBYQA"}}
    f = tmp_path / "opt.json"
    f.write_text(json.dumps(study))
    cli = run_kite("optimize", f, check=False)
    assert cli.returncode == 2
    with pytest.raises(kp.InputError) as e:
        kp.optimize(f)
    assert cli.stderr.strip() == f"kite optimize: {e.value}"
    assert "tension_mx_N" in str(e.value) and "tension_max_N" in str(e.value)
    with pytest.raises(kp.InputError, match="LN_BOBYQ"):
        kp.optimize({**study, "constraints": [], "local": {"algorithm": "LN_BOBYQ"}})


def test_existing_checkpoint_needs_resume(tmp_path):
    out = tmp_path / "g.json"
    (tmp_path / "g.json.checkpoint").write_text("")
    with pytest.raises(kp.InputError, match="resume"):
        kp.sweep_grid(axes={"V0": [5, 6]}, output=out)
