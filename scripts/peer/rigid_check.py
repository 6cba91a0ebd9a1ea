#!/usr/bin/env python3
"""Sanity checks for exudyn_slider_crank.py.

1. Near-rigid limit: E x 1000 (EA and EI).  w_mid must be ~1000x smaller than
   for steel and the slider x(t) must follow the rigid slider-crank kinematics
   x = l1 cos th + sqrt(l2^2 - l1^2 sin^2 th).
2. Crank-pin / joint constraint residuals and the slider's y = 0.
3. Spectrum of w_mid (steel): peaks expected at the crank harmonics and near
   the first pinned-pinned bending frequency pi^2 sqrt(EI/(rho A l2^4)).

Usage: python3 rigid_check.py [--elements 16 --step 2.5e-6]
"""

import argparse
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exudyn_slider_crank import build_and_solve, L1, L2, E_STEEL, INERTIA, RHO, AREA  # noqa: E402


def rigid_slider_x(th):
    return L1 * np.cos(th) + np.sqrt(L2**2 - L1**2 * np.sin(th) ** 2)


def spectrum_peaks(t, w, fmax=6000.0, rel=0.01):
    n = len(w)
    nf = 2**16
    W = np.abs(np.fft.rfft((w - w.mean()) * np.hanning(n), nf))
    fr = np.fft.rfftfreq(nf, t[1] - t[0]) * 2 * np.pi
    pk = [i for i in range(1, len(W) - 1)
          if W[i] > W[i - 1] and W[i] > W[i + 1] and W[i] > rel * W.max() and fr[i] < fmax]
    return [(float(fr[i]), float(W[i] / W.max())) for i in pk]


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--elements", type=int, default=16)
    p.add_argument("--step", type=float, default=2.5e-6)
    a = p.parse_args()
    w1 = math.pi**2 * math.sqrt(E_STEEL * INERTIA / (RHO * AREA * L2**4))
    print("first pinned-pinned bending frequency pi^2 sqrt(EI/(rho A l2^4)) = %.1f rad/s" % w1)
    print("N=%d h=%g\n" % (a.elements, a.step))
    print("| omega | E factor | max abs w_mid [m] | max abs (x_slider - x_rigid) [m] | "
          "max abs crank-pin error [m] | max abs y_B [m] |")
    print("|---|---|---|---|---|---|")
    spectra = {}
    for om in (150.0, 300.0):
        for ef in (1.0, 1000.0):
            r = build_and_solve(om, a.elements, a.step, e_factor=ef)
            t = r["t"]
            th = om * t
            ex = np.max(np.abs(r["xs"] - rigid_slider_x(th)))
            ea = max(np.max(np.abs(r["xA"] - L1 * np.cos(th))), np.max(np.abs(r["yA"] - L1 * np.sin(th))))
            eb = max(np.max(np.abs(r["yB"])), np.max(np.abs(r["xB"] - r["xs"])))
            print("| %g | %g | %.4e | %.4e | %.1e | %.1e |" % (om, ef, np.max(np.abs(r["w_mid"])), ex, ea, eb))
            if ef == 1.0:
                spectra[om] = spectrum_peaks(t, r["w_mid"])
    print()
    for om, pk in spectra.items():
        print("spectrum peaks of w_mid, omega=%g (rad/s, amplitude rel. to largest): %s"
              % (om, ", ".join("%.0f (%.3f)" % x for x in pk)))
    print("(frequency resolution of the 0.1 s record: 2 pi / 0.1 = 63 rad/s)")


if __name__ == "__main__":
    main()
