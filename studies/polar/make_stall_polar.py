#!/usr/bin/python3
"""Writes stall_example.csv, the illustrative polar of a kite with stall (docs/model.md,
"A polar table in place of Eqs. 5-6").

It is not a measured polar. Below stall it is the paper's own lift and drag laws (Eqs. 5-6
with the baseline's a0 = 2 pi, AR = 4, e0 = 0.9, alpha_L0 = -4 deg, CD0 = 0.1), so that the
two models differ by stall alone; past it, a flat plate's normal force (CN = CDmax sin
alpha, CDmax = 1.2 as Viterna and Corrigan's 1.11 + 0.018 AR gives for AR = 4) with 0.08
more drag for the separated wake, reached through a logistic blend centred at +12 deg
(positive stall) and -10 deg (negative stall), 1.5 deg wide. CLmax is 0.86 at 9.5 deg.

    /usr/bin/python3 studies/polar/make_stall_polar.py   # rewrites the CSV beside it
"""
import math
import os

A0, AR, E0, ALPHA_L0, CD0 = 2.0 * math.pi, 4.0, 0.9, math.radians(-4.0), 0.1
CD_MAX, CD_WAKE = 1.2, 0.08
STALL_POS, STALL_NEG, WIDTH = math.radians(12.0), math.radians(-10.0), math.radians(1.5)


def coefficients(alpha):
    """CL and CD at the effective angle of attack alpha (rad)."""
    slope = A0 / (1.0 + A0 / (math.pi * AR))
    cl_att = slope * (alpha - ALPHA_L0)
    cd_att = CD0 + cl_att ** 2 / (math.pi * AR * E0)
    cl_sep = CD_MAX * math.sin(alpha) * math.cos(alpha)
    cd_sep = CD0 + CD_WAKE + CD_MAX * math.sin(alpha) ** 2
    # 0 in attached flow, 1 when separated, on either side.
    sep = 1.0 / (1.0 + math.exp(-(alpha - STALL_POS) / WIDTH)) + 1.0 / (1.0 + math.exp((alpha - STALL_NEG) / WIDTH))
    return (1.0 - sep) * cl_att + sep * cl_sep, (1.0 - sep) * cd_att + sep * cd_sep


def main():
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "stall_example.csv")
    with open(path, "w") as out:
        out.write("# An illustrative kite polar with stall (not measured): the paper's Eqs. 5-6 below stall,\n"
                  "# a flat plate's normal force past it; written by studies/polar/make_stall_polar.py.\n")
        out.write("alpha_deg,CL,CD\n")
        for k in range(-360, 361):  # the whole circle, -180 to 180 deg, every 0.5 deg
            a = 0.5 * k
            cl, cd = coefficients(math.radians(a))
            # (+ 0.0 writes a rounded -0 as 0)
            out.write(f"{a:g},{round(cl, 6) + 0.0:.6f},{round(cd, 6) + 0.0:.6f}\n")
    print("wrote", path)


if __name__ == "__main__":
    main()
