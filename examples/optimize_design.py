"""An optimisation from Python: the load and the counterweight that give the most power
at V0 = 7 m/s with the tether below 3.5 kN and the arm within +-50 deg, then the best
design simulated again with its trace. Usage: optimize_design.py."""
import numpy as np

import kitepower as kp

study = {
    "base": {"V0": 7},
    "variables": [{"name": "WLOAD", "lower": 20, "upper": 300},
                  {"name": "WCTR", "lower": 100, "upper": 500}],
    "objective": "power_W",
    "constraints": ["tension_max_N <= 3500", "arm_angle_max_deg <= 50", "arm_angle_min_deg >= -50"],
    "global": {"algorithm": "GN_DIRECT_L", "max_evaluations": 60},
    "local": {"algorithm": "LN_BOBYQA", "max_evaluations": 60, "xtol": 1e-5},
    "starts": 2,
    "seed": 7,
}
res = kp.optimize(study)
print(res)
if not res.success:
    raise SystemExit("no feasible design")
print("best:", {k: round(v, 3) for k, v in res.x.items()}, f"power {res.objective:.1f} W,",
      f"cp {res.metrics['cp']:.4f} (the base design, WLOAD 80 N and WCTR 300 N: {res.baseline['metrics']['power_W']:.1f} W)")
for text, margin in res.margins.items():
    print(f"  {text}: margin {margin:.1f}")
h = res.history
print(f"{res.nfev} evaluations, {int(h['feasible'].sum())} feasible; "
      f"best objective by phase: " + ", ".join(
          f"{ph} {np.nanmax(np.where(h['feasible'] & (h['phase'] == ph), h['objective'], np.nan)):.1f} W"
          for ph in ("global", "local") if (h["phase"] == ph).any()))

r = kp.simulate(res.best, trace=True)
assert r.metrics["power_W"] == res.objective  # the same design, the same bits
print(f"its orbit: period {r.metrics['period_s']:.3f} s, tether tension "
      f"{r.trace['Ft_N'].min():.0f} to {r.trace['Ft_N'].max():.0f} N over {len(r.trace['t_s'])} trace rows")
