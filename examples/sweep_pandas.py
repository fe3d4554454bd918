"""A custom sweep into a pandas frame: load and counterweight at three wind speeds, the best
load of each, and the frame written as CSV. Usage: sweep_pandas.py [OUTPUT.csv]."""
import sys

import numpy as np

import kitepower as kp

grid = kp.sweep_grid(
    base={"alpha_asc": 18, "alpha_dsc": -18},
    axes={"V0": [5, 6, 7], "WCTR": [250, 300, 350], "WLOAD": np.linspace(20, 200, 19)},
    threads=None,  # one per core; the grid is the same on any number
)
df = grid.to_pandas()
print(grid)
print(df["status"].value_counts().to_string())

ok = df[df["status"] == "converged"]
best = ok.loc[ok.groupby(["V0", "WCTR"])["cp"].idxmax(), ["V0", "WCTR", "WLOAD", "cp", "power_W", "period_s"]]
print("\nThe best load for each wind speed and counterweight:")
print(best.to_string(index=False))

df.to_csv(sys.argv[1] if len(sys.argv) > 1 else "sweep_pandas.csv")
