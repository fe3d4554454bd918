#!/usr/bin/env python3
"""Draw the gust study's figures from kitepower's result files.

Usage:  plot_transient.py RESULTS_DIR

RESULTS_DIR holds what `make reproduce-transient` writes: gust_amplitude.json (the result
grid of studies/transient/gust_amplitude.json, `kite sweep`) and gust_trace.csv with
gust.json (`kite transient ... --trace`, the largest recovered gust). It draws
gust_response.png (peak and minimum tension and the recovery time against the gust's
amplitude, beside the steady orbit's) and gust_trace.png (the tension, the arm angle and
the reference wind through that gust, with the steady orbit's envelope). Exits 1 when an
input is missing. Needs Python 3 with matplotlib (Debian: python3-matplotlib, for
/usr/bin/python3).
"""

import csv
import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - depends on the machine
    sys.exit("plot_transient.py: matplotlib is not available to " + sys.executable +
             "; on Debian install python3-matplotlib and run this script with /usr/bin/python3")


def load(path):
    if not os.path.exists(path):
        sys.exit("plot_transient.py: " + path + " is missing (make reproduce-transient writes it)")
    with open(path) as f:
        return json.load(f)


def response(results):
    grid = load(os.path.join(results, "gust_amplitude.json"))
    pts = [p for p in grid["points"] if "tension_max_N" in p["metrics"]]
    amp = [p["parameters"]["gust_amplitude"] for p in pts]
    m = [p["metrics"] for p in pts]
    fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(6.4, 6.4), sharex=True)
    ax1.plot(amp, [x["tension_max_N"] for x in m], "o-", label="peak tension, through the gust")
    ax1.plot(amp, [x["tension_min_N"] for x in m], "s-", label="minimum tension, through the gust")
    ax1.axhline(m[0]["steady_tension_max_N"], color="gray", ls="--", label="steady orbit's peak and minimum")
    ax1.axhline(m[0]["steady_tension_min_N"], color="gray", ls="--")
    ax1.set_ylabel("tether tension (N)")
    ax1.legend(fontsize=8)
    ax1.grid(alpha=0.3)
    rec = [(a, x["recovery_s"]) for a, x, p in zip(amp, m, pts) if p["status"] == "recovered"]
    ax2.plot([a for a, _ in rec], [r for _, r in rec], "o-", color="C2")
    ax2.set_ylabel("recovery time (s)")
    ax2.set_xlabel("gust amplitude A (m/s), one-minus-cos over %g s" % grid["study"]["base"].get("gust_duration", 10))
    ax2.grid(alpha=0.3)
    fig.suptitle("The baseline through one-minus-cos gusts")
    fig.tight_layout()
    out = os.path.join(results, "gust_response.png")
    fig.savefig(out, dpi=120)
    print("wrote " + out)


def trace(results):
    summary = load(os.path.join(results, "gust.json"))
    path = os.path.join(results, "gust_trace.csv")
    if not os.path.exists(path):
        sys.exit("plot_transient.py: " + path + " is missing")
    with open(path) as f:
        rows = list(csv.DictReader(f))
    t = [float(r["t_s"]) for r in rows]
    steady = summary["steady"]["metrics"]
    fig, axes = plt.subplots(3, 1, figsize=(7.2, 7.2), sharex=True)
    series = [("Ft_N", "tension (N)", "tension_max_N", "tension_min_N"),
              ("theta_deg", "arm angle (deg)", "arm_angle_max_deg", "arm_angle_min_deg"),
              ("V0_mps", "reference wind V0 (m/s)", None, None)]
    for ax, (col, label, hi, lo) in zip(axes, series):
        ax.plot(t, [float(r[col]) for r in rows], lw=0.8)
        if hi:
            ax.axhline(steady[hi], color="gray", ls="--", lw=0.8)
            ax.axhline(steady[lo], color="gray", ls="--", lw=0.8)
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (s)")
    w = summary["wind"]
    fig.suptitle("A %g m/s gust over %g s: %s after %.0f s (dashed: the steady orbit's envelope)" %
                 (w["gust_amplitude"], w["gust_duration"], summary["status"],
                  summary["metrics"].get("recovery_s", float("nan"))), fontsize=10)
    fig.tight_layout()
    out = os.path.join(results, "gust_trace.png")
    fig.savefig(out, dpi=120)
    print("wrote " + out)


def main(argv):
    if len(argv) != 2 or argv[1].startswith("-"):
        print(__doc__, file=sys.stderr)
        return 2
    response(argv[1])
    trace(argv[1])
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
