#!/usr/bin/env python3
"""Draw cp against the load (or the wind) with the rigid tether and with elastic lines.

Usage:  plot_tether.py GRID.json [OUTPUT.png]
        plot_tether.py --paper RIGID_DIR SLACK_DIR OUTPUT.png

GRID.json is a result grid of `kite sweep` over a study with a `tether_EA` axis and a
`WLOAD` or `V0` axis (studies/tether/cp_vs_load.json, studies/tether/cp_vs_wind.json).
Two panels: cp against the normalised load W* (or V0), one curve per tether stiffness
(0: the paper's rigid tether), and the slack time per cycle of the elastic lines. Points
that did not converge are left out. OUTPUT defaults to GRID.png (x.json -> x.png).

With --paper: the paper's studies (Figs. 6-12) beside their slack-tether versions, one
panel a figure: RIGID_DIR holds the grids of studies/paper/figNN_*.json as `kite sweep`
names them (figNN_NAME.json), SLACK_DIR those of studies/tether/paper/ (figNN_NAME_slack.json).
cp against W* (Fig. 6: against V0), one colour per value of the study's first axis, the
rigid tether solid and the slack-capable line (EA = 3e5 N) dashed.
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


PAPER = ["fig06_cp_vs_wind", "fig07_wind_load", "fig08_kite_area", "fig09_timing",
         "fig10_counterweight", "fig11_camber", "fig12_aspect_ratio"]


def first_axis(grid):
    """The parameter of the study's first axis when it has two (a zip: its first), else None."""
    axes = grid["study"]["axes"]
    if len(axes) < 2:
        return None
    a = axes[0]
    return a["parameter"] if "parameter" in a else a["zip"][0]["parameter"]


def paper(rigid_dir, slack_dir, out):
    fig, axs = plt.subplots(2, 4, figsize=(16, 7.5))
    for ax, name in zip(axs.flat, PAPER):
        with open(os.path.join(rigid_dir, name + ".json")) as f:
            rigid = json.load(f)
        with open(os.path.join(slack_dir, name + "_slack.json")) as f:
            slack = json.load(f)
        outer = first_axis(rigid)
        wind = name == "fig06_cp_vs_wind"
        colours = {}
        for grid, style in ((rigid, "-"), (slack, "--")):
            curves = {}
            for p in grid["points"]:
                curves.setdefault(p["parameters"][outer] if outer else None, []).append(p)
            for key, pts in curves.items():
                ok = [p for p in pts if p["status"] in SUCCESS]
                x = [p["parameters"]["V0"] if wind else p["metrics"]["load_normalized"] for p in ok]
                line, = ax.plot(x, [p["metrics"]["cp"] for p in ok], style, ms=2, color=colours.get(key),
                                label=("%s = %g" % (outer, key)) if outer and style == "-" else None)
                colours[key] = line.get_color()
        ax.set_title(name.replace("_", " "), fontsize=10)
        ax.set_xlabel("$V_0$ (m/s)" if wind else "$W^*$")
        ax.set_ylabel("$C_p$")
        ax.grid(alpha=0.3)
        if outer:
            ax.legend(fontsize=7)
    key = axs.flat[-1]
    key.axis("off")
    key.plot([], [], "k-", label="rigid tether (the paper's)")
    key.plot([], [], "k--", label="elastic line, EA = 3e5 N")
    key.legend(loc="center")
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    print("wrote " + out)
    return 0


def main(argv):
    if len(argv) == 5 and argv[1] == "--paper":
        return paper(argv[2], argv[3], argv[4])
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
