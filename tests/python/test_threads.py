"""Threads: the grid does not depend on them, and a sweep in one Python thread leaves the
others running (the GIL is released while the engine works)."""
import threading
import time

import numpy as np

import kitepower as kp
from conftest import SOURCE, without_seconds


def test_one_and_two_threads_give_identical_grids():
    study = SOURCE / "studies" / "paper" / "fig08_kite_area.json"
    one = kp.sweep(study, threads=1)
    two = kp.sweep(study, threads=2)
    assert len(one) > 100
    assert without_seconds(one.document) == without_seconds(two.document)
    assert one.points == two.points


def _gaps_while(work):
    """Runs `work` in a thread and a pure-Python loop here meanwhile; returns the thread's
    duration and the longest pause of this loop while the thread ran."""
    done = threading.Event()
    out = {}

    def target():
        t0 = time.perf_counter()
        out["result"] = work()
        out["seconds"] = time.perf_counter() - t0
        done.set()

    t = threading.Thread(target=target)
    ticks = []
    t.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        sum(i * i for i in range(2000))  # Python work that needs the GIL
    t.join()
    return out, float(np.max(np.diff(ticks))) if len(ticks) > 1 else float("inf"), len(ticks)


def test_sweep_in_a_thread_does_not_block_another():
    axes = {"WLOAD": np.linspace(20, 200, 60), "V0": np.linspace(5, 7, 10)}
    out, gap, n = _gaps_while(lambda: kp.sweep_grid(axes=axes, threads=1))
    assert out["result"].complete and len(out["result"]) == 600
    # The sweep takes far longer than any pause of the loop here: were the GIL held, the
    # loop would stop for the whole sweep.
    assert out["seconds"] > 0.3, out
    assert gap < out["seconds"] / 4, (gap, out["seconds"], n)


def test_simulate_in_a_thread_does_not_block_another():
    # The reference method at a quarter of its step: about 0.3 s of work on an idle core.
    out, gap, n = _gaps_while(lambda: kp.simulate(method="converged", WLOAD=100, dt=0.0005))
    assert out["result"].ok
    assert out["seconds"] > 0.1, out
    assert gap < out["seconds"] / 4, (gap, out["seconds"], n)
