#!/usr/bin/env python3
"""Draw the paper's figures from kitepower's result files, and write the summary table.

Usage:  plot.py RESULTS_DIR

RESULTS_DIR holds what `make reproduce` writes: baseline_converged.json and
baseline_trace.csv (Figs. 3-5) and one result grid per paper study (fig06_*.json ...
fig12_*.json, written by `kite sweep`). Each figure is drawn from those files alone, as
the paper lays it out, to RESULTS_DIR/figNN_*.png; RESULTS_DIR/summary.md puts each value
the paper states (docs/validation.md, "What the paper reports") beside the project's figure.

A figure whose input file is missing is skipped with a note on stderr; the script exits
with status 1 if any was skipped, so `make reproduce` cannot pass silently without them.
Needs Python 3 with matplotlib (Debian: python3-matplotlib, for /usr/bin/python3).

        plot.py --site RESULTS_DIR

draws an optimal power curve and its annual energy instead, from RESULTS_DIR/
site_power_curve.json (`kite power-curve`) and RESULTS_DIR/aep.json (`kite aep`):
site_power_curve.png (electrical and mechanical power), site_settings.png (cp and the
optimal settings) and site_energy.png (the energy and the hours per wind-speed bin).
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
        "plot.py: matplotlib is not available to " + sys.executable +
        "; on Debian install python3-matplotlib and run this script with /usr/bin/python3"
    )

SUCCESS = ("converged", "completed")
LABELS = {
    "V0": ("V_0", "m/s"),
    "AK": ("A_K", "m$^2$"),
    "WCTR": ("W_{CTR}", "N"),
    "alpha_L0": (r"\alpha_{L0}", "deg"),
    "AR": ("AR", ""),
}
missing = []


def load_grid(results, name):
    path = os.path.join(results, name + ".json")
    if not os.path.exists(path):
        missing.append(path)
        print("plot.py: " + path + " is missing; its figure is skipped", file=sys.stderr)
        return None
    with open(path) as f:
        return json.load(f)


def good_points(grid):
    return [p for p in grid["points"] if p["status"] in SUCCESS]


def families(grid):
    """Points grouped by the study's first axis (the curve family), in axis order."""
    key = grid["study"]["axes"][0]["parameter"]
    out = {}
    for p in good_points(grid):
        # A polar axis's value is the file as the study writes it (null: Eqs. 5-6).
        out.setdefault(p["polar"] if key == "polar" else p["parameters"][key], []).append(p)
    return key, out


def family_label(key, value):
    if key == "polar":
        return "polar " + os.path.basename(value) if value is not None else "Eqs. 5-6 (no polar)"
    sym, unit = LABELS.get(key, (key, ""))
    return "$%s$ = %g %s" % (sym, value, unit)


def metric(points, name):
    return [p["metrics"][name] for p in points]


def save(fig, results, name):
    fig.tight_layout()
    path = os.path.join(results, name + ".png")
    fig.savefig(path, dpi=120)
    plt.close(fig)
    print("plot.py: wrote " + path)


def family_plot(results, grid_name, out_name, title, with_flywheel=False):
    grid = load_grid(results, grid_name)
    if grid is None:
        return
    key, fams = families(grid)
    ncols = 2 if with_flywheel else 1
    fig, axes = plt.subplots(1, ncols, figsize=(5.5 * ncols, 4.2), squeeze=False)
    for value, pts in fams.items():
        lab = family_label(key, value)
        axes[0][0].plot(metric(pts, "load_normalized"), metric(pts, "cp"), "o-", ms=3, label=lab)
        if with_flywheel:
            axes[0][1].plot(metric(pts, "flywheel_mean_radps"), metric(pts, "cp"), "o-", ms=3, label=lab)
    axes[0][0].set_xlabel(r"normalized load $W^* = W_{LOAD} / (\frac{1}{2}\rho \langle V\rangle^2 A_K)$")
    axes[0][0].set_ylabel(r"power coefficient $C_p$")
    axes[0][0].set_title("(a) " + title if with_flywheel else title)
    if with_flywheel:
        axes[0][1].set_xlabel(r"mean flywheel speed $\langle\omega_F\rangle$ (rad/s)")
        axes[0][1].set_ylabel(r"power coefficient $C_p$")
        axes[0][1].set_title("(b) " + title)
    for ax in axes[0]:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    save(fig, results, out_name)


def read_trace(results):
    path = os.path.join(results, "baseline_trace.csv")
    if not os.path.exists(path):
        missing.append(path)
        print("plot.py: " + path + " is missing; Figs. 3-5 are skipped", file=sys.stderr)
        return None
    with open(path) as f:
        rows = list(csv.DictReader(f))
    cols = {k: [float(r[k]) for r in rows] for k in rows[0]}
    t0 = cols["t_s"][0]
    cols["t"] = [t - t0 for t in cols["t_s"]]  # time from the cycle's start (time 1)
    return cols


def cycle_times(tr):
    """Times 1-6 of Table 1 within the traced cycle."""
    t, eng, om, alpha = tr["t"], tr["engaged"], tr["omega_radps"], tr["alpha_deg"]
    marks = {"1": t[0]}
    for i in range(1, len(t)):
        if eng[i] > eng[i - 1] and "2" not in marks:
            marks["2"] = t[i]
        if eng[i] < eng[i - 1] and "4" not in marks:
            marks["4"] = t[i]
        if om[i - 1] > 0 >= om[i] and "5" not in marks:
            marks["5"] = t[i]
        if alpha[i] < alpha[i - 1] - 1e-9 and "3" not in marks:
            marks["3"] = t[i - 1]
        if alpha[i] > alpha[i - 1] + 1e-9 and "3" in marks and "6" not in marks:
            marks["6"] = t[i - 1]
    return marks


def mark_times(ax, marks):
    for label, tm in marks.items():
        ax.axvline(tm, color="0.6", lw=0.6, ls=":")
        ax.annotate(label, (tm, 0.98), xycoords=("data", "axes fraction"), fontsize=7, ha="left", va="top",
                    xytext=(2, 0), textcoords="offset points", color="0.4")


def trace_figures(results):
    tr = read_trace(results)
    if tr is None:
        return
    t = tr["t"]
    marks = cycle_times(tr)
    xl = "time from the arm minimum (s), one cycle of the converged orbit"

    fig, ax = plt.subplots(2, 1, figsize=(6.5, 6), sharex=True)
    ax[0].plot(t, tr["theta_deg"])
    ax[0].set_ylabel(r"arm angle $\theta$ (deg)")
    ax[0].set_title("(a) rocking arm motion")
    ax[1].plot(t, tr["omega_radps"], label=r"arm $\omega$")
    ax[1].plot(t, tr["omegaG_radps"], label=r"gear G $\omega_G$")
    ax[1].plot(t, tr["omegaF_radps"], label=r"flywheel $\omega_F$")
    ax[1].set_ylabel("angular velocity (rad/s)")
    ax[1].set_title("(b) angular velocities")
    ax[1].set_xlabel(xl)
    ax[1].legend(fontsize=8)
    for a in ax:
        mark_times(a, marks)
        a.grid(alpha=0.3)
    save(fig, results, "fig03_arm_motion")

    fig, ax = plt.subplots(3, 1, figsize=(6.5, 8), sharex=True)
    ax[0].plot(t, tr["theta_deg"], label=r"$\theta$ (deg)")
    ax[0].plot(t, tr["omegaF_radps"], label=r"$\omega_F$ (rad/s)")
    ax[0].plot(t, [10 * w for w in tr["omega_radps"]], label=r"$10\,\omega$ (rad/s)")
    ax[0].set_title(r"(a) $\theta$, $\omega_F$ and $\omega$")
    ax[0].legend(fontsize=8)
    ax[1].plot(t, tr["Ft_N"])
    ax[1].set_ylabel(r"tether tension $F_t$ (N)")
    ax[1].set_title("(b) tether tension")
    ax[2].plot(t, tr["PK_W"], label=r"kite power $P_K$ (Eq. 25)")
    ax[2].plot(t, tr["PLOAD_W"], label=r"load power $P_{LOAD}$ (Eq. 24)")
    ax[2].set_ylabel("power (W)")
    ax[2].set_title("(c) instantaneous power")
    ax[2].set_xlabel(xl)
    ax[2].legend(fontsize=8)
    for a in ax:
        mark_times(a, marks)
        a.grid(alpha=0.3)
    save(fig, results, "fig04_power_mechanism")

    fig = plt.figure(figsize=(11, 7))
    a1 = fig.add_subplot(2, 2, 1)
    a1.plot(t, tr["phi_deg"], label=r"tether angle $\phi$")
    a1.plot(t, tr["gamma_deg"], label=r"kite motion angle $\gamma$")
    a1.plot(t, tr["alpha_eff_deg"], label=r"$\alpha_{eff}$")
    a1.set_ylabel("angle (deg)")
    a1.set_title(r"(a) $\phi$, $\gamma$ and $\alpha_{eff}$")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(2, 2, 3, sharex=a1)
    a2.plot(t, tr["VR_mps"], label=r"$V_R$ (m/s)")
    a2.plot(t, tr["VK_mps"], label=r"$V_K$ (m/s)")
    a2.plot(t, [cl / cd for cl, cd in zip(tr["CL"], tr["CD"])], label="L/D")
    a2.set_title(r"(b) $V_R$, $V_K$ and L/D")
    a2.set_xlabel(xl)
    a2.legend(fontsize=8)
    for a in (a1, a2):
        mark_times(a, marks)
        a.grid(alpha=0.3)
    a3 = fig.add_subplot(1, 2, 2)
    a3.plot(tr["x_m"], tr["z_m"])
    a3.set_xlabel("x from the pivot B (m)")
    a3.set_ylabel("z (m)")
    a3.set_title("(c) kite position over the converged cycle")
    a3.set_aspect("equal", adjustable="datalim")
    a3.grid(alpha=0.3)
    save(fig, results, "fig05_kite")


def fig06(results):
    """Fig. 6 (Cp against V0 at the fixed load), with power beside it, and the optimal
    power curve (the best load at each V0, studies/optimize/power_curve.json) when it
    was run."""
    grid = load_grid(results, "fig06_cp_vs_wind")
    if grid is None:
        return
    pts = good_points(grid)
    opt = load_optimal_curve(results)
    load = pts[0]["parameters"]["WLOAD"]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for a, key, label in ((ax[0], "cp", r"power coefficient $C_p$"), (ax[1], "power_W", "power (W)")):
        a.plot([p["parameters"]["V0"] for p in pts], metric(pts, key), "o-", ms=3,
               label=r"fixed load $W_{LOAD}$ = %g N (Fig. 6)" % load)
        if opt:
            a.plot([p["parameters"]["V0"] for p in opt], metric(opt, key), "s--", ms=3,
                   label="best load at each $V_0$ (kite optimize)")
        a.set_xlabel(r"reference wind speed $V_0$ (m/s)")
        a.set_ylabel(label)
        a.grid(alpha=0.3)
        a.legend(fontsize=8)
    ax[0].set_title("(a) power coefficient against wind speed")
    ax[1].set_title("(b) power against wind speed")
    save(fig, results, "fig06_cp_vs_wind")


def load_optimal_curve(results):
    """The optimal power curve grid, when the optimisation studies were run."""
    for path in (os.path.join(results, "..", "optimize", "power_curve.json"),):
        if os.path.exists(path):
            with open(path) as f:
                return good_points(json.load(f))
    return None


def fig09(results):
    grid = load_grid(results, "fig09_timing")
    if grid is None:
        return
    pts = good_points(grid)
    w = metric(pts, "load_normalized")
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(w, metric(pts, "period_s"), "o-", ms=3, label=r"cycle time $T_C$")
    ax.plot(w, metric(pts, "engaged_s"), "s-", ms=3, label=r"engaged $T_{24}$")
    ax.plot(w, metric(pts, "disengaged_s"), "^-", ms=3, label=r"disengaged $T_{42}$")
    ax.set_xlabel(r"normalized load $W^*$")
    ax.set_ylabel("time (s)")
    ax.set_title("System period, engagement and disengagement times")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, results, "fig09_timing")


# ---------------------------------------------------------------- summary table


def peak(points, key="cp"):
    return max(points, key=lambda p: p["metrics"][key]) if points else None


def interpolate(curve, x):
    """Linear interpolation in a sorted [(x, y)] list; None outside its range."""
    for (x0, y0), (x1, y1) in zip(curve, curve[1:]):
        if x0 <= x <= x1 and x1 > x0:
            return y0 + (y1 - y0) * (x - x0) / (x1 - x0)
    return None


def row(quantity, paper, ours, diff):
    return "| %s | %s | %s | %s |" % (quantity, paper, ours, diff)


def rel(ours, paper):
    return "%+.1f %%" % (100.0 * (ours - paper) / paper)


def inside(value, lo, hi):
    return "inside" if lo <= value <= hi else "outside"


def holds(ok):
    return "holds" if ok else "**does not hold**"


def summary(results):
    lines = [
        "# Reproduction summary",
        "",
        "Each value the paper states (kitepower's docs/validation.md, \"What the paper reports\"; read by eye from",
        "its figures, so approximate) beside the project's figure. Baseline values come from `baseline_converged.json`",
        "and `baseline_trace.csv` (the converged periodic orbit); the others from the sweep grids in this directory. W* is",
        "`load_normalized`; `<omegaF>` is `flywheel_mean_radps`.",
        "",
        "| Quantity | Paper | kitepower | Difference |",
        "|---|---|---|---|",
    ]
    base_path = os.path.join(results, "baseline_converged.json")
    if os.path.exists(base_path):
        with open(base_path) as f:
            m = json.load(f)["metrics"]
        tr = read_trace(results)
        lines += [
            row("Baseline period T_C", "about 3.0 s", "%.3f s" % m["period_s"], rel(m["period_s"], 3.0)),
            row("Mean flywheel speed", "about 65 rad/s", "%.2f rad/s" % m["flywheel_mean_radps"],
                rel(m["flywheel_mean_radps"], 65.0)),
            row("Power", "about 1 kW", "%.1f W" % m["power_W"], rel(m["power_W"], 1000.0)),
            row("Peak tether tension", "about 2500 N", "%.0f N" % m["tension_max_N"], rel(m["tension_max_N"], 2500.0)),
            row("Mean tether angle", "about 70 deg", "%.1f deg" % m["tether_angle_mean_deg"],
                rel(m["tether_angle_mean_deg"], 70.0)),
            row("Arm maximum", "about 40 deg", "%.1f deg" % m["arm_angle_max_deg"], rel(m["arm_angle_max_deg"], 40.0)),
            row("L/D, largest", "about 5", "%.2f" % m["lift_to_drag_max"], rel(m["lift_to_drag_max"], 5.0)),
            row("L/D, smallest", "about -2", "%.2f" % m["lift_to_drag_min"], rel(m["lift_to_drag_min"], -2.0)),
            row("Peak kite speed V_K", "about 5 m/s", "%.2f m/s" % m["kite_speed_max_mps"],
                rel(m["kite_speed_max_mps"], 5.0)),
            row("Peak relative wind V_R", "about 15 m/s", "%.2f m/s" % m["relative_wind_max_mps"],
                rel(m["relative_wind_max_mps"], 15.0)),
            row("Mean wind at the kite <V>, V0 = 6 m/s", "9.96 m/s", "%.3f m/s" % m["wind_mean_mps"],
                rel(m["wind_mean_mps"], 9.96)),
        ]
        if tr:
            marks = cycle_times(tr)
            eng = [i for i, e in enumerate(tr["engaged"]) if e > 0.5]
            idle = [i for i, e in enumerate(tr["engaged"]) if e <= 0.5]
            # Time-weighted means over the traced steps (the steps are uniform between events).
            def mean(col, idx):
                return sum(tr[col][i] for i in idx) / len(idx)
            lines += [
                row("Tether tension in ascent (engaged)", "about 2000 N", "%.0f N (mean)" % mean("Ft_N", eng),
                    rel(mean("Ft_N", eng), 2000.0)),
                row("Time of peak tension", "time 6 (the shift to ascent)",
                    "%.2f s after time 1; times 2, 6 at %s s" % (tr["t"][max(range(len(tr["t"])), key=lambda i: tr["Ft_N"][i])],
                                                              ", ".join("%.2f" % marks.get(k, float("nan")) for k in ("2", "6"))),
                    "peaks just after time 2, not at 6"),
                row("Tether tension in descent (idle)", "about 100 N", "%.0f N (mean)" % mean("Ft_N", idle),
                    rel(mean("Ft_N", idle), 100.0)),
                row("alpha_eff while engaged (times 2-4)", "about 10 deg", "%.2f deg (mean), %.2f max"
                    % (mean("alpha_eff_deg", eng), m["alpha_eff_max_deg"]), rel(mean("alpha_eff_deg", eng), 10.0)),
                row("alpha_eff while idle (times 4-2)", "about -2 deg", "%.2f deg (mean)" % mean("alpha_eff_deg", idle),
                    rel(mean("alpha_eff_deg", idle), -2.0)),
            ]
    g7 = load_grid(results, "fig07_wind_load")
    if g7:
        key, fams = families(g7)
        for v0, paper_v in ((5.0, 8.31), (7.0, 11.6)):
            pts = fams.get(v0, [])
            near = min(pts, key=lambda p: abs(p["parameters"]["WLOAD"] - 80.0)) if pts else None
            if near:
                lines.append(row("<V>, V0 = %g m/s (WLOAD = %g N)" % (v0, near["parameters"]["WLOAD"]),
                                 "%g m/s" % paper_v, "%.3f m/s" % near["metrics"]["wind_mean_mps"],
                                 rel(near["metrics"]["wind_mean_mps"], paper_v)))
        for v0 in (6.0, 7.0):
            b = peak(fams.get(v0, []))
            if b:
                w = b["metrics"]["load_normalized"]
                om = b["metrics"]["flywheel_mean_radps"]
                lines.append(row("Fig. 7: W* at peak Cp, V0 = %g" % v0, "0.06-0.08", "%.3f" % w, inside(w, 0.06, 0.08)))
                lines.append(row("Fig. 7: <omegaF> at peak Cp, V0 = %g" % v0, "50-70 rad/s", "%.1f rad/s" % om,
                                 inside(om, 50.0, 70.0)))
        peaks = {v: peak(p) for v, p in fams.items()}
        if all(peaks.values()) and len(peaks) >= 2:
            order = sorted(peaks)
            more_power = all(peaks[a]["metrics"]["power_W"] < peaks[b]["metrics"]["power_W"]
                             for a, b in zip(order, order[1:]))
            lines.append(row("Fig. 7: higher wind, more power (best load)", "yes",
                             ", ".join("%.0f W" % peaks[v]["metrics"]["power_W"] for v in order), holds(more_power)))
            # Cp compared at the same W* (the figure's abscissa), where both curves have one.
            pairs = higher = 0
            for a, b in zip(order, order[1:]):
                curve = sorted((p["metrics"]["load_normalized"], p["metrics"]["cp"]) for p in fams[b])
                for p in fams[a]:
                    cp_b = interpolate(curve, p["metrics"]["load_normalized"])
                    if cp_b is not None:
                        pairs += 1
                        higher += cp_b > p["metrics"]["cp"]
            lines.append(row("Fig. 7: higher wind, higher Cp for most loads (same W*)", "yes",
                             "%d of %d points" % (higher, pairs), holds(2 * higher > pairs)))
            best7 = peaks.get(7.0)
            if best7:
                p = best7["metrics"]["power_W"]
                lines.append(row("Conclusions: power at V0 = 7 m/s, best load", "about 1800 W",
                                 "%.0f W (WLOAD = %g N)" % (p, best7["parameters"]["WLOAD"]), rel(p, 1800.0)))
    g6 = load_grid(results, "fig06_cp_vs_wind")
    if g6:
        b = peak(good_points(g6))
        v = b["parameters"]["V0"]
        lines.append(row("Fig. 6: V0 of peak Cp", "5-6 m/s", "%g m/s (Cp %.4f)" % (v, b["metrics"]["cp"]),
                         inside(v, 5.0, 6.0)))
    g8 = load_grid(results, "fig08_kite_area")
    if g8:
        _, fams = families(g8)
        cps = {a: peak(p)["metrics"]["cp"] for a, p in fams.items() if p}
        spread = (max(cps.values()) - min(cps.values())) / (sum(cps.values()) / len(cps))
        lines.append(row("Fig. 8: peak Cp changes little with kite area", "small change",
                         ", ".join("%g m2: %.4f" % (a, c) for a, c in sorted(cps.items())),
                         "spread %.0f %% of the mean" % (100 * spread)))
    g9 = load_grid(results, "fig09_timing")
    if g9:
        pts = good_points(g9)
        tc = metric(pts, "period_s")
        t24 = metric(pts, "engaged_s")
        lines.append(row("Fig. 9: T_C stays near 3 s", "about 3.0 s", "%.2f-%.2f s" % (min(tc), max(tc)),
                         rel(sum(tc) / len(tc), 3.0) + " (mean)"))
        grows = all(b >= a for a, b in zip(t24, t24[1:]))
        lines.append(row("Fig. 9: T24 grows with load", "yes", "%.2f to %.2f s" % (t24[0], t24[-1]), holds(grows)))
        near = min(pts, key=lambda p: abs(p["metrics"]["load_normalized"] - 0.06))
        duty = near["metrics"]["engaged_s"] / near["metrics"]["period_s"]
        lines.append(row("Fig. 9: duty cycle T24/T_C near W* = 0.06", "about 50 %",
                         "%.0f %% (W* = %.3f)" % (100 * duty, near["metrics"]["load_normalized"]), rel(duty, 0.5)))
    for name, label, paper, better in (
        ("fig10_counterweight", "Fig. 10: less counterweight, more power", "yes, small variation", min),
        ("fig11_camber", "Fig. 11: more camber (alpha_L0 lower), much more power", "yes, large", min),
        ("fig12_aspect_ratio", "Fig. 12: higher aspect ratio, more power", "yes", max),
    ):
        g = load_grid(results, name)
        if not g:
            continue
        key, fams = families(g)
        pw = {v: peak(p)["metrics"]["power_W"] for v, p in fams.items() if p}
        order = sorted(pw, reverse=(better is min))  # from the worst design to the best
        ok = all(pw[a] < pw[b] for a, b in zip(order, order[1:]))
        lines.append(row(label + " (best load)", paper,
                         ", ".join("%s %g: %.0f W" % (key, v, pw[v]) for v in order), holds(ok)))
    path = os.path.join(results, "summary.md")
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")
    print("plot.py: wrote " + path)


def site_figures(results):
    """The power curve, cp and the settings against wind speed, and the energy per bin."""
    grid = load_grid(results, "site_power_curve")
    path = os.path.join(results, "aep.json")
    aep = None
    if os.path.exists(path):
        with open(path) as f:
            aep = json.load(f)
    else:
        missing.append(path)
        print("plot.py: " + path + " is missing; its figure is skipped", file=sys.stderr)
    if grid is not None:
        pts = good_points(grid)
        v = [p["parameters"]["V0"] for p in pts]
        pc = grid["power_curve"]
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.plot(v, metric(pts, "power_W"), "o-", ms=3, label="mechanical (shaft)")
        ax.plot(v, metric(pts, "power_electrical_W"), "s-", ms=3,
                label="electrical (efficiency %g)" % pc["efficiency"])
        for at, name in ((pc["cut_in_mps"], "cut-in"), (pc["cut_out_mps"], "cut-out")):
            if at is not None:
                ax.axvline(at, color="0.6", ls=":")
                ax.text(at, ax.get_ylim()[1] * 0.95, " " + name, fontsize=8, color="0.4")
        ax.set_xlabel(r"wind speed $V_0$ at $z_0$ (m/s)")
        ax.set_ylabel("mean cycle power (W)")
        ax.set_title("optimal power curve: " + grid["study"].get("name", ""))
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        save(fig, results, "site_power_curve")

        names = [x["name"] for x in grid["study"]["variables"]]
        fig, axes = plt.subplots(1, len(names) + 1, figsize=(3.2 * (len(names) + 1), 3.4), squeeze=False)
        axes[0][0].plot(v, metric(pts, "cp"), "o-", ms=3)
        axes[0][0].set_ylabel(r"$C_p$")
        for ax, name in zip(axes[0][1:], names):
            ax.plot(v, [p["parameters"][name] for p in pts], "o-", ms=3)
            ax.set_ylabel(name)
        for ax in axes[0]:
            ax.set_xlabel(r"$V_0$ (m/s)")
            ax.grid(alpha=0.3)
        save(fig, results, "site_settings")
    if aep is not None:
        bins = aep["bins"]
        mid = [0.5 * (b["from_mps"] + b["to_mps"]) for b in bins]
        width = [0.9 * (b["to_mps"] - b["from_mps"]) for b in bins]
        fig, ax = plt.subplots(figsize=(6.5, 4.2))
        ax.bar(mid, [1000.0 * b["energy_MWh"] for b in bins], width=width, color="tab:blue", alpha=0.8)
        ax.set_xlabel(r"wind speed at $z_0$ (m/s)")
        ax.set_ylabel("energy per bin (kWh a year)", color="tab:blue")
        twin = ax.twinx()
        twin.plot(mid, [b["hours"] for b in bins], "o-", ms=3, color="tab:orange")
        twin.set_ylabel("hours a year in the bin", color="tab:orange")
        ax.set_title("%s: %.3g MWh a year, capacity factor %.3f" % (
            aep["distribution"]["given"], aep["aep_MWh"], aep["capacity_factor"]))
        ax.grid(alpha=0.3)
        save(fig, results, "site_energy")
    return 1 if missing else 0


def main(argv):
    if len(argv) == 3 and argv[1] == "--site":
        return site_figures(argv[2])
    if len(argv) != 2 or argv[1].startswith("-"):
        print(__doc__.strip(), file=sys.stderr)
        return 2
    results = argv[1]
    if not os.path.isdir(results):
        print("plot.py: " + results + " is not a directory", file=sys.stderr)
        return 2
    trace_figures(results)
    fig06(results)
    family_plot(results, "fig07_wind_load", "fig07_wind_load", "effect of wind speed", with_flywheel=True)
    family_plot(results, "fig08_kite_area", "fig08_kite_area", "effect of kite area (weight scaled)", with_flywheel=True)
    fig09(results)
    family_plot(results, "fig10_counterweight", "fig10_counterweight", "effect of counterweight")
    family_plot(results, "fig11_camber", "fig11_camber", "effect of airfoil camber")
    family_plot(results, "fig12_aspect_ratio", "fig12_aspect_ratio", "effect of aspect ratio")
    summary(results)
    return 1 if missing else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
