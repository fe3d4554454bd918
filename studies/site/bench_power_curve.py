#!/usr/bin/env python3
"""Benchmark of `kite power-curve` on a power-curve study (default: the shipped site study).

Runs the study with warm starts (the study as shipped) and without (`"warm_start": false`),
each on one and on two threads, alternated over --reps rounds so that a change in the
machine's load falls on every variant, and prints the wall time of each run, the
evaluations and right-hand sides of each variant, the ratios, and whether the curve is the
same on one and two threads. Usage:

    /usr/bin/python3 studies/site/bench_power_curve.py [--kite build/kite] [--study FILE] [--reps N]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time


def run(kite, study, threads, out):
    t0 = time.monotonic()
    subprocess.run([kite, "power-curve", study, "--threads", str(threads), "--output", out, "--quiet"], check=True)
    wall = time.monotonic() - t0
    with open(out) as f:
        grid = json.load(f)
    return wall, grid


def without_times(grid):
    """The grid without the figures that differ from run to run (its timings)."""
    g = json.loads(json.dumps(grid))
    g["summary"].pop("seconds", None)
    for p in g["points"]:
        p.pop("seconds", None)
    return g


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--kite", default="build/kite")
    ap.add_argument("--study", default="studies/site/site_power_curve.json")
    ap.add_argument("--reps", type=int, default=2)
    a = ap.parse_args()
    with open(a.study) as f:
        study = json.load(f)
    base_dir = os.path.dirname(os.path.abspath(a.study))
    if isinstance(study.get("base"), str):
        study["base"] = os.path.join(base_dir, study["base"])
    with tempfile.TemporaryDirectory() as tmp:
        files = {}
        for warm in (True, False):
            s = dict(study, warm_start=warm)
            files[warm] = os.path.join(tmp, "warm.json" if warm else "cold.json")
            with open(files[warm], "w") as f:
                json.dump(s, f)
        variants = [(True, 2), (True, 1), (False, 2), (False, 1)]
        walls = {v: [] for v in variants}
        grids = {}
        for rep in range(a.reps):
            for v in variants:
                wall, grid = run(a.kite, files[v[0]], v[1], os.path.join(tmp, "out.json"))
                walls[v].append(wall)
                grids[v] = grid
                print(f"round {rep + 1}: {'warm' if v[0] else 'cold'}, {v[1]} thread(s): {wall:.2f} s", flush=True)
    print(f"\nkite power-curve {a.study}: {len(study_points(grids[(True, 2)]))} wind speeds, "
          f"{len(study['variables'])} variables, best of {a.reps} round(s)")
    for v in variants:
        pc = grids[v]["power_curve"]
        print(f"  {'warm' if v[0] else 'cold'} starts, {v[1]} thread(s): {min(walls[v]):6.2f} s "
              f"(median {statistics.median(walls[v]):.2f} s), {pc['evaluations']} evaluations, "
              f"{pc['rhs_evaluations']:,} right-hand sides, cut-in {pc['cut_in_mps']} m/s, cut-out {pc['cut_out_mps']} m/s, "
              f"at most {pc['max_power_electrical_W']:.1f} W electrical")
    w2, w1, c2, c1 = (min(walls[v]) for v in variants)
    rw = grids[(True, 2)]["power_curve"]["rhs_evaluations"]
    rc = grids[(False, 2)]["power_curve"]["rhs_evaluations"]
    print(f"  warm starts: {c2 / w2:.2f} x faster on 2 threads, {c1 / w1:.2f} x on 1; {rc / rw:.2f} x fewer right-hand sides")
    print(f"  2 threads against 1: {w1 / w2:.2f} x (warm), {c1 / c2:.2f} x (cold)")
    same = all(without_times(grids[(w, 1)]) == without_times(grids[(w, 2)]) for w in (True, False))
    print(f"  the curve on 1 and 2 threads: {'identical' if same else 'DIFFERENT'}")
    power = [p["metrics"].get("power_W") for p in grids[(True, 2)]["points"]]
    cold = [p["metrics"].get("power_W") for p in grids[(False, 2)]["points"]]
    diffs = [abs(x / y - 1) for x, y in zip(power, cold) if x and y]
    print(f"  warm against cold: largest relative difference in power {max(diffs):.2e} over {len(diffs)} speeds")
    print(f"summary: {w2:.2f} s on 2 threads with warm starts (target: under 30 s)")
    return 0 if same else 1


def study_points(grid):
    return grid["points"]


if __name__ == "__main__":
    sys.exit(main())
