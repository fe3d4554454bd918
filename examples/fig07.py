"""The paper's Fig. 7: power coefficient against normalised load and against mean flywheel
speed, for V0 = 5, 6 and 7 m/s. Usage: fig07.py [OUTPUT.png] (default fig07.png)."""
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import kitepower as kp

grid = kp.sweep_grid(axes={"V0": [5, 6, 7], "WLOAD": np.linspace(10, 220, 43)})
df = grid.to_records()
fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
for v0 in (5, 6, 7):
    d = df[(df["V0"] == v0) & (df["status"] == "converged")]
    left.plot(d["load_normalized"], d["cp"], "o-", ms=3, label=f"V0 = {v0} m/s")
    right.plot(d["flywheel_mean_radps"], d["cp"], "o-", ms=3)
left.set(xlabel="normalised load W*", ylabel="power coefficient Cp")
right.set(xlabel="mean flywheel speed (rad/s)")
left.legend()
fig.suptitle("Fig. 7: effect of wind speed")
fig.savefig(sys.argv[1] if len(sys.argv) > 1 else "fig07.png", dpi=120, bbox_inches="tight")
