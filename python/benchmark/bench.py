"""Benchmark of the Python layer: what a call through kitepower costs beyond the C++ it runs.

  PYTHONPATH=build/python /usr/bin/python3 python/benchmark/bench.py [--kite build/kite] [--blocks 7]

1. simulate: the median time of one kitepower.simulate() call against the same evaluation
   called from C++ in the same process (kitepower._core.time_simulate, which times
   kite::simulate alone), in alternated blocks; the overhead is their ratio minus one.
2. sweep: points per second of kitepower.sweep() against the `kite sweep` program on the
   same study and threads, alternated; both write the grid (JSON and CSV) to a file.
Prints its figures; docs/performance.md keeps the history.
"""
import argparse
import json
import os
import pathlib
import statistics
import subprocess
import sys
import tempfile
import time

import kitepower as kp

DESIGNS = [("baseline", {}), ("V0=7, WLOAD=120", {"V0": 7, "WLOAD": 120}),
           ("AK=15, WK=33", {"AK": 15, "WK": 33})]


def simulate_overhead(blocks, reps, method):
    print(f"simulate, method {method}: median per call over {blocks} alternated blocks of {reps} calls")
    print("  C++: kite::simulate in a C++ loop; Python: kitepower.simulate(); inner: the same call's")
    print("  kite::simulate alone (result.seconds); layer: Python - inner, the cost of the Python layer")
    print(f"{'design':<18} {'C++ us':>8} {'Python us':>10} {'inner us':>9} {'Py/C++-1':>9} {'layer us':>9} "
          f"{'layer %':>8}  Py/C++-1 per block")
    for label, values in DESIGNS:
        cpp_blocks, py_blocks, inner_blocks, layer_blocks = [], [], [], []
        for _ in range(blocks):
            cpp_blocks.append(statistics.median(kp._core.time_simulate(None, values, method, reps)))
            times, inner = [], []
            for _ in range(reps):
                t0 = time.perf_counter()
                r = kp.simulate(method=method, **values)
                times.append(time.perf_counter() - t0)
                inner.append(r.seconds)
            py_blocks.append(statistics.median(times))
            inner_blocks.append(statistics.median(inner))
            layer_blocks.append(statistics.median(t - i for t, i in zip(times, inner)))
        ratios = [p / c - 1.0 for p, c in zip(py_blocks, cpp_blocks)]
        med = lambda xs: statistics.median(xs) * 1e6
        print(f"{label:<18} {med(cpp_blocks):>8.1f} {med(py_blocks):>10.1f} {med(inner_blocks):>9.1f} "
              f"{statistics.median(ratios) * 100:>8.2f}% {med(layer_blocks):>9.1f} "
              f"{med(layer_blocks) / med(inner_blocks) * 100:>7.2f}%  " + " ".join(f"{r * 100:+.1f}" for r in ratios))


def sweep_rate(kite, study, threads, blocks):
    doc = json.loads(pathlib.Path(study).read_text())
    n = len(kp.sweep(study, threads=threads))  # warm-up, and the number of points
    print(f"\nsweep {doc['name']} ({n} points, {threads} threads): points per second over {blocks} alternated runs")
    print("  whole: the process (kite sweep) or the call (kitepower.sweep), writing the grid;")
    print("  engine: the grid's summary.seconds, the sweep engine's own wall time")
    cli_rate, py_rate, cli_engine, py_engine = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(blocks):
            out = os.path.join(tmp, "cli.json")
            t0 = time.perf_counter()
            subprocess.run([kite, "sweep", study, "--threads", str(threads), "--output", out, "--quiet"], check=True)
            cli_rate.append(n / (time.perf_counter() - t0))
            cli_engine.append(n / json.loads(pathlib.Path(out).read_text())["summary"]["seconds"])
            t0 = time.perf_counter()
            g = kp.sweep(study, threads=threads, output=os.path.join(tmp, "py.json"))
            py_rate.append(n / (time.perf_counter() - t0))
            py_engine.append(n / g.summary["seconds"])
    for what, c, p in (("whole", cli_rate, py_rate), ("engine", cli_engine, py_engine)):
        ratios = [a / b for a, b in zip(p, c)]
        print(f"{what:<7} kite sweep {statistics.median(c):6.0f} points/s, kitepower.sweep {statistics.median(p):6.0f} "
              f"points/s, Python/kite {statistics.median(ratios):.3f} (per run: " +
              " ".join(f"{r:.3f}" for r in ratios) + ")")


def main():
    here = pathlib.Path(__file__).resolve().parents[2]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kite", default=str(here / "build" / "kite"), help="the kite program (default build/kite)")
    ap.add_argument("--blocks", type=int, default=7, help="alternated blocks or runs (default 7)")
    ap.add_argument("--reps", type=int, default=200, help="simulate calls per block (default 200)")
    ap.add_argument("--threads", type=int, default=2, help="sweep threads (default 2)")
    ap.add_argument("--study", default=str(here / "studies" / "paper" / "fig08_kite_area.json"),
                    help="sweep study (default studies/paper/fig08_kite_area.json)")
    a = ap.parse_args()
    print(f"kitepower {kp.__version__}, Python {sys.version.split()[0]}")
    simulate_overhead(a.blocks, a.reps, "orbit")
    sweep_rate(a.kite, a.study, a.threads, a.blocks)


if __name__ == "__main__":
    main()
