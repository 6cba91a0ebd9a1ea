#!/usr/bin/env python3
"""Convergence study for exudyn_slider_crank.py (both crank speeds).

Runs a time-step sweep at fixed element count and an element sweep at fixed
time step, plus integrator / Newton-tolerance cross-checks at the chosen
setting, and prints Markdown tables of the RMS difference between successive
refinements relative to RMS(w_mid) of the finer run.

Usage:
  python3 convergence_study.py --workdir /tmp/peer_conv [--omegas 150 300]
Curves of every run are written to WORKDIR/w_<omega>_N<N>_h<h>_<tag>.csv.
"""

import argparse
import json
import os
import sys
import time

import numpy as np
import exudyn as exu

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exudyn_slider_crank import build_and_solve  # noqa: E402


def rms(x):
    return float(np.sqrt(np.mean(np.asarray(x) ** 2)))


def rel_rms(coarse, fine):
    return rms(coarse - fine) / rms(fine)


def rel_max(coarse, fine):
    return float(np.max(np.abs(coarse - fine)) / np.max(np.abs(fine)))


def run(workdir, omega, n_el, h, tag="trap", **kw):
    fn = os.path.join(workdir, "w_%g_N%d_h%g_%s.csv" % (omega, n_el, h, tag))
    if os.path.exists(fn):
        d = np.loadtxt(fn, delimiter=",", skiprows=1)
        with open(fn + ".time") as f:
            wall = float(f.read())
        return d[:, 1], wall
    t0 = time.time()
    r = build_and_solve(omega, n_el, h, **kw)
    wall = time.time() - t0
    np.savetxt(fn, np.column_stack([r["t"], r["w_mid"]]), delimiter=",",
               header="t,w_mid", comments="", fmt="%.12e")
    with open(fn + ".time", "w") as f:
        f.write("%.3f" % wall)
    print("  done omega=%g N=%d h=%g %s: %.1fs max|w|=%.6e" % (omega, n_el, h, tag, wall,
          np.max(np.abs(r["w_mid"]))), file=sys.stderr, flush=True)
    return r["w_mid"], wall


def table(rows, header):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for r in rows:
        out.append("| " + " | ".join(r) + " |")
    return "\n".join(out)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--workdir", required=True)
    p.add_argument("--omegas", type=float, nargs="+", default=[150.0, 300.0])
    p.add_argument("--n-fixed", type=int, default=32, help="elements for the step sweep")
    p.add_argument("--steps", type=float, nargs="+",
                   default=[2e-5, 1e-5, 5e-6, 2.5e-6, 1.25e-6, 6.25e-7])
    p.add_argument("--h-fixed", type=float, default=1.25e-6, help="step for the element sweep")
    p.add_argument("--elements", type=int, nargs="+", default=[4, 8, 16, 32, 64, 128])
    p.add_argument("--golden-n", type=int, default=64)
    p.add_argument("--golden-h", type=float, default=6.25e-7)
    p.add_argument("--json", default=None)
    a = p.parse_args()
    os.makedirs(a.workdir, exist_ok=True)
    summary = {}
    print("Exudyn %s, numpy %s" % (exu.__version__, np.__version__))
    for om in a.omegas:
        print("\n## omega = %g rad/s\n" % om)
        res = {}
        # --- time-step sweep ---
        rows, prev = [], None
        for h in a.steps:
            w, wall = run(a.workdir, om, a.n_fixed, h)
            r = [("%g" % h), "%d" % a.n_fixed, "%.1f" % wall, "%.6e" % np.max(np.abs(w)), "%.6e" % rms(w)]
            if prev is None:
                r += ["-", "-"]
            else:
                r += ["%.3e" % rel_rms(prev, w), "%.3e" % rel_max(prev, w)]
            rows.append(r)
            prev = w
            res[("h", h)] = w
        print("### time-step sweep (N = %d, trapezoidal)\n" % a.n_fixed)
        print(table(rows, ["h [s]", "N", "wall [s]", "max abs w [m]", "RMS w [m]",
                           "rel RMS diff to previous (coarser)", "rel max diff"]))
        # --- element sweep ---
        rows, prev = [], None
        for n in a.elements:
            w, wall = run(a.workdir, om, n, a.h_fixed)
            r = ["%d" % n, ("%g" % a.h_fixed), "%.1f" % wall, "%.6e" % np.max(np.abs(w)), "%.6e" % rms(w)]
            if prev is None:
                r += ["-", "-"]
            else:
                r += ["%.3e" % rel_rms(prev, w), "%.3e" % rel_max(prev, w)]
            rows.append(r)
            prev = w
            res[("N", n)] = w
        print("\n### element sweep (h = %g s, trapezoidal)\n" % a.h_fixed)
        print(table(rows, ["N", "h [s]", "wall [s]", "max abs w [m]", "RMS w [m]",
                           "rel RMS diff to previous (coarser)", "rel max diff"]))
        # --- cross checks at the reference setting (n_fixed, h_fixed) ---
        ref, _ = run(a.workdir, om, a.n_fixed, a.h_fixed)
        rows = []
        checks = [
            ("generalized-alpha rho_inf=1.0", "ga1", dict(integrator="genalpha", rho_inf=1.0)),
            ("generalized-alpha rho_inf=0.9", "ga09", dict(integrator="genalpha", rho_inf=0.9)),
            ("trapezoidal, Newton rtol=atol=1e-4", "tol4", dict(newton_rel_tol=1e-4, newton_abs_tol=1e-4)),
            ("trapezoidal, Newton rtol=1e-8 (atol default)", "rtol8",
             dict(newton_rel_tol=1e-8)),
        ]
        for label, tag, kw in checks:
            try:
                w, wall = run(a.workdir, om, a.n_fixed, a.h_fixed, tag=tag, **kw)
                rows.append([label, "%.1f" % wall, "%.3e" % rel_rms(w, ref), "%.3e" % rel_max(w, ref)])
            except Exception as ex:  # noqa: BLE001
                rows.append([label, "-", "failed: %s" % ex, "-"])
        print("\n### cross-checks vs trapezoidal N=%d h=%g\n" % (a.n_fixed, a.h_fixed))
        print(table(rows, ["variant", "wall [s]", "rel RMS diff", "rel max diff"]))
        # --- golden setting: error estimates by halving h and halving N ---
        if a.golden_n:
            gN, gh = a.golden_n, a.golden_h
            wg, wallg = run(a.workdir, om, gN, gh)
            rows = [["%d" % gN, "%g" % gh, "%.1f" % wallg, "%.6e" % np.max(np.abs(wg)), "%.6e" % rms(wg), "-", "-"]]
            for (n, h, what) in [(gN, 2 * gh, "h x 2"), (gN // 2, gh, "N / 2"), (gN, 0.5 * gh, "h / 2")]:
                w, wall = run(a.workdir, om, n, h)
                rows.append(["%d" % n, "%g" % h, "%.1f" % wall, "%.6e" % np.max(np.abs(w)), "%.6e" % rms(w),
                             "%.3e (%s)" % (rel_rms(w, wg), what), "%.3e" % rel_max(w, wg)])
            print("\n### golden setting N=%d h=%g vs neighbours\n" % (gN, gh))
            print(table(rows, ["N", "h [s]", "wall [s]", "max abs w [m]", "RMS w [m]",
                               "rel RMS diff to golden", "rel max diff"]))
        summary[om] = {"%s=%g" % k: float(np.max(np.abs(v))) for k, v in res.items()}
    if a.json:
        with open(a.json, "w") as f:
            json.dump(summary, f, indent=1)


if __name__ == "__main__":
    main()
