#!/usr/bin/env python3
"""Draw a polar file beside the paper's linear laws, and cp against load by both models.

Usage:  plot_polar.py POLAR.csv COMPARE_GRID.json [OUTPUT.png]
        plot_polar.py POLAR.csv LINEAR_GRID.json POLAR_GRID.json [OUTPUT.png]

Left: CL and CD against the effective angle of attack, the polar's rows and the paper's
Eqs. 5-6 at the baseline (a0 = 2 pi, AR = 4, e0 = 0.9, alpha_L0 = -4 deg, CD0 = 0.1).
Right: cp against WLOAD with the linear laws and with the polar, with each point's range
of alpha_eff over its cycle (the metrics alpha_eff_min_deg and alpha_eff_max_deg) below.
The load sweeps come from one result grid with a polar axis (kite sweep of
studies/polar/cp_load_compare.json: its points with "polar": null are the linear laws',
those whose parameters.polar is POLAR.csv the polar's), or from two grids, one per model.
OUTPUT defaults to docs/polar_stall.png. Needs Python 3 with matplotlib (Debian:
python3-matplotlib, for /usr/bin/python3). docs/model.md, "A polar table in place of
Eqs. 5-6", shows the figure:

    kite sweep studies/polar/cp_load_compare.json --output results/cp_load_compare.json
    /usr/bin/python3 studies/plot_polar.py studies/polar/stall_example.csv results/cp_load_compare.json
"""

import csv
import json
import math
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - depends on the machine
    sys.exit(
        "plot_polar.py: matplotlib is not available to " + sys.executable +
        "; on Debian install python3-matplotlib and run this script with /usr/bin/python3"
    )


def read_polar(path):
    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if line.strip() and not line.lstrip().startswith("#")))
    return ([float(r["alpha_deg"]) for r in rows], [float(r["CL"]) for r in rows], [float(r["CD"]) for r in rows])


def load(path):
    with open(path) as f:
        return json.load(f)


def rows_of(points):
    out = []
    for p in points:
        m = p["metrics"]
        if p["status"] in ("converged", "completed") and "cp" in m:
            out.append((p["parameters"]["WLOAD"], m["cp"], m.get("alpha_eff_min_deg"), m.get("alpha_eff_max_deg")))
    return out


def has_polar_axis(grid):
    return any(a.get("parameter") == "polar" for a in grid["study"]["axes"])


def split_grid(grid, polar_path):
    """The linear laws' rows (polar null) and the polar's (its file is polar_path)."""
    target = os.path.realpath(polar_path)
    linear = [p for p in grid["points"] if p["polar"] is None]
    polar = [p for p in grid["points"]
             if p["polar"] is not None and os.path.realpath(p["parameters"]["polar"]) == target]
    if not linear or not polar:
        sys.exit("plot_polar.py: the grid's polar axis needs null and " + polar_path + " among its values")
    return rows_of(linear), rows_of(polar)


def main(argv):
    if len(argv) not in (3, 4, 5):
        sys.exit(__doc__)
    alpha, cl, cd = read_polar(argv[1])
    first = load(argv[2])
    if has_polar_axis(first):
        if len(argv) == 5:
            sys.exit(__doc__)
        linear, polar = split_grid(first, argv[1])
        rest = argv[3:]
    else:
        if len(argv) < 4:
            sys.exit(__doc__)
        linear, polar = rows_of(first["points"]), rows_of(load(argv[3])["points"])
        rest = argv[4:]
    output = rest[0] if rest else os.path.join(os.path.dirname(__file__), "..", "docs", "polar_stall.png")

    slope = 2 * math.pi / (1 + 2 * math.pi / (math.pi * 4.0))
    lo, hi = -25.0, 35.0
    a_lin = [lo + 0.25 * k for k in range(int((hi - lo) / 0.25) + 1)]
    cl_lin = [slope * math.radians(a + 4.0) for a in a_lin]
    cd_lin = [0.1 + c * c / (math.pi * 4.0 * 0.9) for c in cl_lin]

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.4))
    keep = [i for i, a in enumerate(alpha) if lo <= a <= hi]
    ax1.plot([alpha[i] for i in keep], [cl[i] for i in keep], "C0-", label="CL, polar")
    ax1.plot([alpha[i] for i in keep], [cd[i] for i in keep], "C3-", label="CD, polar")
    ax1.plot(a_lin, cl_lin, "C0--", lw=1, label="CL, Eq. 5")
    ax1.plot(a_lin, cd_lin, "C3--", lw=1, label="CD, Eq. 6")
    if polar:
        ax1.axvspan(min(p[2] for p in polar), max(p[3] for p in polar), color="0.9", zorder=0,
                    label="alpha_eff over the polar's orbits")
    ax1.set_xlim(lo, hi)
    ax1.set_ylim(-0.6, 2.0)
    ax1.set_xlabel("alpha_eff (deg)")
    ax1.set_ylabel("coefficient")
    ax1.set_title(os.path.basename(argv[1]))
    ax1.grid(alpha=0.3)
    ax1.legend(fontsize=8, loc="upper left")

    for rows, style, name in ((linear, "k.-", "linear lift (Eqs. 5-6)"), (polar, "C0o-", "stalled polar")):
        ax2.plot([r[0] for r in rows], [r[1] for r in rows], style, ms=3, label=name)
    ax2.set_xlabel("WLOAD (N)")
    ax2.set_ylabel("cp")
    ax2.set_title("cp against load, V0 = 6 m/s, alpha_asc = 16 deg")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=8, loc="upper left")
    inset = ax2.twinx()
    for rows, style in ((linear, "k:"), (polar, "C0:")):
        inset.plot([r[0] for r in rows], [r[3] for r in rows], style, lw=1)
    inset.set_ylabel("alpha_eff max over the cycle (deg), dotted")
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    print("wrote", output)


if __name__ == "__main__":
    main(sys.argv)
