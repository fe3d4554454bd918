#!/usr/bin/env python3
"""Draw the Sobol' indices that `kite sensitivity` writes as a bar chart.

Usage:  plot_sensitivity.py INDICES.json [OUTPUT.png]

One panel per metric: for each parameter, its first-order index S_i and its total index
ST_i side by side, with the bootstrap confidence intervals as error bars; the parameters
ordered by total index, largest first. OUTPUT defaults to INDICES.png (x.json -> x.png).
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
        "plot_sensitivity.py: matplotlib is not available to " + sys.executable +
        "; on Debian install python3-matplotlib and run this script with /usr/bin/python3"
    )


def value(x):
    return float("nan") if x is None else x


def error_bars(entries, key):
    """The distances from each estimate down to its interval's low end and up to its high end."""
    lows, highs = [], []
    for e in entries:
        v, lo, hi = value(e[key]), value(e[key + "_low"]), value(e[key + "_high"])
        lows.append(max(v - lo, 0.0) if lo == lo else 0.0)
        highs.append(max(hi - v, 0.0) if hi == hi else 0.0)
    return [lows, highs]


def draw(doc, out):
    metrics = doc["metrics"]
    conf = doc["settings"]["confidence"]
    fig, axes = plt.subplots(len(metrics), 1, figsize=(9, 3.2 * len(metrics)), squeeze=False)
    for ax, m in zip(axes[:, 0], metrics):
        entries = sorted(m["indices"], key=lambda e: -value(e["total"]))
        x = range(len(entries))
        width = 0.4
        ax.bar([i - width / 2 for i in x], [value(e["first"]) for e in entries], width,
               yerr=error_bars(entries, "first"), capsize=2, label="first order $S_i$")
        ax.bar([i + width / 2 for i in x], [value(e["total"]) for e in entries], width,
               yerr=error_bars(entries, "total"), capsize=2, label="total $S_{Ti}$")
        ax.set_xticks(list(x))
        ax.set_xticklabels([e["parameter"] for e in entries], rotation=30, ha="right")
        ax.axhline(0.0, color="black", linewidth=0.6)
        ax.set_ylabel("Sobol' index")
        ax.set_title("%s: %d base rows (%d left out), %d%% bootstrap intervals"
                     % (m["metric"], m["rows"], m["dropped"], round(100 * conf)))
        ax.legend(loc="upper right")
    fig.suptitle(doc["study"]["name"])
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main(argv):
    if len(argv) not in (2, 3):
        sys.exit(__doc__)
    src = argv[1]
    out = argv[2] if len(argv) == 3 else os.path.splitext(src)[0] + ".png"
    with open(src) as f:
        doc = json.load(f)
    if "metrics" not in doc or "settings" not in doc:
        sys.exit("plot_sensitivity.py: " + src + " is not the output of kite sensitivity")
    draw(doc, out)
    print("wrote " + out)


if __name__ == "__main__":
    main(sys.argv)
