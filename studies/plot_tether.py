#!/usr/bin/env python3
"""Draw cp against the load (or the wind) with the rigid tether and with elastic lines.

Usage:  plot_tether.py GRID.json [OUTPUT.png]

GRID.json is a result grid of `kite sweep` over a study with a `tether_EA` axis and a
`WLOAD` or `V0` axis (studies/tether/cp_vs_load.json, studies/tether/cp_vs_wind.json).
Two panels: cp against the normalised load W* (or V0), one curve per tether stiffness
(0: the paper's rigid tether), and the slack time per cycle of the elastic lines. Points
that did not converge are left out. OUTPUT defaults to GRID.png (x.json -> x.png).
Needs Python 3 with matplotlib (Debian: python3-matplotlib, for /usr/bin/python3).
"""

import json
import os
import sys

try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:  # pragma: no cover - depends on the machine
    sys.exit(
        "plot_tether.py: matplotlib is not available to " + sys.executable +
        "; on Debian install python3-matplotlib and run this script with /usr/bin/python3"
    )

SUCCESS = ("converged", "completed")


def label(EA):
    return "rigid tether" if EA == 0 else "EA = %.0e N" % EA


def main(argv):
    if len(argv) not in (2, 3):
        sys.exit(__doc__)
    grid_path = argv[1]
    out = argv[2] if len(argv) == 3 else os.path.splitext(grid_path)[0] + ".png"
    with open(grid_path) as f:
        grid = json.load(f)
    points = grid["points"]
    across = "WLOAD" if "WLOAD" in points[0]["parameters"] and any(
        p["parameters"]["WLOAD"] != points[0]["parameters"]["WLOAD"] for p in points) else "V0"
    curves = {}
    for p in points:
        curves.setdefault(p["parameters"]["tether_EA"], []).append(p)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.2))
    for EA in sorted(curves):
        ok = [p for p in curves[EA] if p["status"] in SUCCESS]
        if across == "WLOAD":
            x = [p["metrics"]["load_normalized"] for p in ok]
        else:
            x = [p["parameters"]["V0"] for p in ok]
        ax.plot(x, [p["metrics"]["cp"] for p in ok], "o-", ms=3, label=label(EA))
        if EA > 0:
            bx.plot(x, [p["metrics"]["slack_s"] / p["metrics"]["period_s"] for p in ok], "o-", ms=3,
                    label=label(EA))
        failed = len(curves[EA]) - len(ok)
        if failed:
            print("%s: %d of %d points did not converge" % (label(EA), failed, len(curves[EA])))
    xl = "normalised load $W^*$" if across == "WLOAD" else "$V_0$ (m/s)"
    ax.set_xlabel(xl)
    ax.set_ylabel("$C_p$")
    ax.set_title("power coefficient")
    ax.grid(alpha=0.3)
    ax.legend()
    bx.set_xlabel(xl)
    bx.set_ylabel("slack time / period")
    bx.set_title("time the line is slack")
    bx.grid(alpha=0.3)
    bx.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    print("wrote " + out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
