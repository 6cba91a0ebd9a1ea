#!/usr/bin/env python3
"""SciPy peer of flexcrank's REDUCED model of the paper rig (issue 5), for a timing ratio
and an independent check of the equations. Not part of CI; results in SCIPY.md.

The model is reimplemented from the equations documented in src/mechanism/ (reduced.rs,
kinematics.rs, axial_force.rs, shape.rs), not translated from their code: the rod
integrals are evaluated by Gauss-Legendre quadrature of their definitions instead of the
closed forms of shape.rs. For a driven crank theta1 = theta0 + omega t and N pinned-pinned
lateral modes v(s, t) = sum_k q_k sin(k pi s / l2) of the rod (floating frame at the
crank pin, no axial field):

    Me q'' = l1 omega^2 sin(th1 - th2) b - th2'' sv + th2'^2 Me q - (K + Kg(t)) q - D q'
             - g cos(th2) b

with Me = rho A int phi phi^T, K = E I int phi'' phi''^T, b = rho A int phi,
sv = rho A int s phi, Kg = int N(s, t) phi' phi'^T and the quasi-static axial force
N(s) = n0 + n1 s + n2 s^2 of axial_force.rs (rigid-body inertia of the rod, slider
balance at s = l2). Rig values: experiments/rigs/paper-rig.toml (read with tomllib).
Initial state: rod straight and at rest in the rotating frame (q = q' = 0, `rigid`).

    python3 scripts/peer/scipy_reduced.py                     # full study (SCIPY.md)
    python3 scripts/peer/scipy_reduced.py --csv results/rigs/paper-rig.csv

The study (1) computes a converged DOP853 run (rtol 1e-13), (2) finds the tolerance
whose max |w_mid| error vs that run matches flexcrank's preset (Numerov h = 5e-5 s:
1.1e-9 m), (3) times solve_ivp at that tolerance (median of --repeat runs), (4) compares w_mid
with `flexcrank simulate experiments/rigs/paper-rig.toml` (its CSV) and with a converged
flexcrank run (DOPRI5 rtol 1e-12), and (5) times flexcrank's response back to back
(examples/response.rs, 2000 responses per process, median of --repeat processes) for
the ratio; --flexcrank-us adds the ratio to a criterion median.
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import statistics
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import scipy
from scipy.integrate import solve_ivp

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "experiments" / "rigs" / "paper-rig.toml"


class ReducedModel:
    """Rod integrals, kinematics, axial force and right-hand side of the reduced model."""

    def __init__(self, rig: dict):
        crank, rod, slider, drive = rig["crank"], rig["rod"], rig["slider"], rig["drive"]
        assert drive["mode"] == "driven" and not rod["axial"]
        self.l1, self.l2 = crank["length"], rod["length"]
        self.n = rod["lateral_modes"]
        self.omega, self.theta0 = drive["omega"], drive.get("theta0", 0.0)
        self.g = rig.get("gravity", 0.0)
        area = rod["width"] * rod["height"]
        second_moment = rod["width"] * rod["height"] ** 3 / 12.0
        self.rho_a = rod["density"] * area
        ei = rod["youngs_modulus"] * second_moment
        m2 = self.rho_a * self.l2  # rod mass
        self.j2 = rod.get("inertia", m2 * self.l2**2 / 3.0)  # about the crank pin
        self.s2 = 0.5 * m2 * self.l2  # first moment about the crank pin
        self.m3 = slider.get("mass", slider.get("mass_ratio", 0.0) * m2)
        self.stiffening = rod.get("geometric_stiffening", False)
        zeta = rod.get("damping_ratio", 0.0)

        # Rod integrals by Gauss-Legendre quadrature on [0, l2] (200 points: exact to
        # rounding for these trigonometric-polynomial integrands).
        x, w = np.polynomial.legendre.leggauss(200)
        s = 0.5 * self.l2 * (x + 1.0)
        w = 0.5 * self.l2 * w
        k = np.arange(1, self.n + 1)[:, None]
        kp = k * math.pi / self.l2
        phi = np.sin(kp * s)  # (n, points)
        dphi = kp * np.cos(kp * s)
        ddphi = -(kp**2) * phi
        self.me = self.rho_a * (phi * w) @ phi.T
        self.k = ei * (ddphi * w) @ ddphi.T
        self.b = self.rho_a * phi @ w
        self.sv = self.rho_a * phi @ (w * s)
        self.geo = [(dphi * w * s**j) @ dphi.T for j in range(3)]
        self.mid = np.sin(k[:, 0] * math.pi / 2.0)
        self.me_inv = np.linalg.inv(self.me)
        # modal damping D = Me Phi diag(2 zeta w_i) Phi^T Me (zero for the paper rig)
        if zeta:
            evals, evecs = scipy.linalg.eigh(self.k, self.me)
            core = evecs @ np.diag(2.0 * zeta * np.sqrt(evals)) @ evecs.T
            self.damp = self.me @ core @ self.me
        else:
            self.damp = np.zeros((self.n, self.n))

    def kinematics(self, t: float):
        """Closed-form rigid slider-crank (l1 sin th1 + l2 sin th2 = 0), constant omega."""
        w = self.omega
        th1 = self.theta0 + w * t
        s1, c1 = math.sin(th1), math.cos(th1)
        r = self.l1 / self.l2
        s2 = -r * s1
        c2 = math.sqrt(1.0 - s2 * s2)
        dth2 = -r * c1 * w / c2
        ddth2 = (r * s1 * w * w + s2 * dth2 * dth2) / c2
        ddx = -self.l1 * c1 * w * w - self.l2 * (c2 * dth2 * dth2 + s2 * ddth2)
        return s1, c1, s2, c2, dth2, ddth2, ddx

    def axial_force(self, s1, c1, s2, c2, dth2, ddth2, ddx):
        """N(s) = n0 + n1 s + n2 s^2 (tension positive) from the rod's rigid inertia."""
        w2 = self.omega**2
        ax, ay = -self.l1 * w2 * c1, -self.l1 * w2 * s1  # crank-pin acceleration
        a_axial = ax * c2 + ay * s2
        cross = c2 * ay - s2 * ax
        shear = (self.j2 * ddth2 + self.s2 * cross + self.s2 * self.g * c2) / self.l2
        n_end = (shear * s2 - self.m3 * ddx) / c2
        n1 = self.rho_a * (a_axial + self.g * s2)
        n2 = -0.5 * self.rho_a * dth2 * dth2
        n0 = n_end - n1 * self.l2 - n2 * self.l2**2
        return n0, n1, n2

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        n = self.n
        q, qd = y[:n], y[n:]
        s1, c1, s2, c2, dth2, ddth2, ddx = self.kinematics(t)
        stiff = self.k - self.me * (dth2 * dth2)
        if self.stiffening:
            n0, n1, n2 = self.axial_force(s1, c1, s2, c2, dth2, ddth2, ddx)
            stiff = stiff + n0 * self.geo[0] + n1 * self.geo[1] + n2 * self.geo[2]
        s12 = s1 * c2 - c1 * s2  # sin(th1 - th2)
        force = self.b * (self.l1 * self.omega**2 * s12 - self.g * c2) - self.sv * ddth2
        acc = self.me_inv @ (force - stiff @ q - self.damp @ qd)
        return np.concatenate((qd, acc))


def load_rig(path: Path) -> dict:
    with path.open("rb") as f:
        return tomllib.load(f)


def simulate(model: ReducedModel, rig: dict, rtol: float, atol: float):
    sim = rig["simulation"]
    times = np.linspace(0.0, sim["t_end"], sim["samples"])
    sol = solve_ivp(model.rhs, (0.0, sim["t_end"]), np.zeros(2 * model.n), method="DOP853",
                    t_eval=times, rtol=rtol, atol=atol)
    assert sol.success, sol.message
    return times, model.mid @ sol.y[: model.n], sol.nfev


def flexcrank_w_mid(csv_path: Path | None, sets: tuple[str, ...] = ()) -> tuple[np.ndarray, str]:
    """w_mid of `flexcrank simulate experiments/rigs/paper-rig.toml [--set ...]` (CSV)."""
    if csv_path is None:
        exe = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "flexcrank"
        args = ["simulate", str(RIG.relative_to(ROOT))] + [a for kv in sets for a in ("--set", kv)]
        cmd = [str(exe), *args]
        if not exe.exists():
            cmd = ["cargo", "run", "--release", "--locked", "--quiet", "--", *args]
        out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, check=True).stdout
        rows = list(csv.DictReader(out.splitlines()))
        source = " ".join(["flexcrank", *args])
    else:
        rows = list(csv.DictReader(csv_path.open()))
        source = str(csv_path)
    return np.array([float(r["w_mid"]) for r in rows]), source


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--csv", type=Path, help="flexcrank simulate CSV (default: run the CLI)")
    ap.add_argument("--repeat", type=int, default=7, help="timed runs (median reported)")
    ap.add_argument("--target-error", type=float, default=1.1e-9,
                    help="flexcrank preset's max |w_mid| error vs converged (m)")
    ap.add_argument("--flexcrank-us", type=float,
                    help="criterion median of paper_rig_response (us), for the ratio")
    args = ap.parse_args()

    rig = load_rig(RIG)
    model = ReducedModel(rig)
    print(f"python {sys.version.split()[0]}, numpy {np.__version__}, scipy {scipy.__version__}")
    print(f"rig {RIG.relative_to(ROOT)}: {model.n} lateral modes, stiffening {model.stiffening}, "
          f"omega {model.omega} rad/s")

    # (1) converged reference
    times, ref, nfev_ref = simulate(model, rig, 1e-13, 1e-18)
    _, ref2, _ = simulate(model, rig, 1e-12, 1e-17)
    print(f"converged: DOP853 rtol 1e-13 atol 1e-18 ({nfev_ref} rhs); "
          f"vs rtol 1e-12: {np.max(np.abs(ref - ref2)):.2e} m; max |w_mid| {np.max(np.abs(ref)):.4e} m")

    # (2) tolerance sweep: atol = rtol * 1e-4 m (w_mid ~ 1e-4 m)
    print("\nrtol      atol      nfev   max|w_mid - converged| (m)")
    sweep = []
    for rtol in [10.0 ** (-e / 4) for e in range(8, 41)]:
        atol = rtol * 1e-4
        _, w, nfev = simulate(model, rig, rtol, atol)
        err = float(np.max(np.abs(w - ref)))
        sweep.append((rtol, atol, nfev, err))
        print(f"{rtol:8.1e}  {atol:8.1e}  {nfev:5d}  {err:.2e}")
    # loosest tolerance from which on every tighter one stays within the target error
    i = len(sweep)
    while i > 0 and sweep[i - 1][3] <= args.target_error:
        i -= 1
    rtol, atol, nfev, err = sweep[min(i, len(sweep) - 1)]
    print(f"matched: rtol {rtol:.1e}, atol {atol:.1e}: error {err:.2e} m "
          f"(target {args.target_error:.1e} m), {nfev} rhs evaluations")

    # (3) timing at the matched tolerance
    runs = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        _, w_match, _ = simulate(model, rig, rtol, atol)
        runs.append(time.perf_counter() - t0)
    med = statistics.median(runs)
    t0 = time.perf_counter()
    for _ in range(1000):
        model.rhs(0.0123, np.full(2 * model.n, 1e-5))
    rhs_us = (time.perf_counter() - t0) / 1000 * 1e6
    print(f"\nsolve_ivp DOP853 at the matched tolerance: median {med * 1e3:.1f} ms of {args.repeat} "
          f"(min {min(runs) * 1e3:.1f}, max {max(runs) * 1e3:.1f}); one rhs call {rhs_us:.1f} us")

    # (4) agreement with flexcrank
    fc, source = flexcrank_w_mid(args.csv)
    assert len(fc) == len(times), (len(fc), len(times))
    print(f"\nflexcrank w_mid from `{source}` ({len(fc)} samples):")
    print(f"  max |flexcrank - scipy converged| = {np.max(np.abs(fc - ref)):.2e} m")
    print(f"  max |flexcrank - scipy matched|   = {np.max(np.abs(fc - w_match)):.2e} m")
    i = int(np.argmax(np.abs(ref)))
    print(f"  at t = {times[i]:.4f} s: flexcrank {fc[i]:.9e} m, scipy {ref[i]:.9e} m")
    if args.csv is None:
        # model check without either integrator's error: both converged
        tight = ("simulation.integrator=dopri5", "simulation.rtol=1e-12", "simulation.atol=1e-16")
        fct, source = flexcrank_w_mid(None, tight)
        print(f"  max |`{source}` - scipy converged| = {np.max(np.abs(fct - ref)):.2e} m")

    # (5) ratio, against flexcrank timed back to back (examples/response.rs: N responses of
    # the paper rig in one process) and, if given, against the criterion median
    fc = time_flexcrank(args.repeat)
    if fc is not None:
        fc_us, fc_min = fc
        print(f"\nflexcrank examples/response: median {fc_us:.1f} us per response, min {fc_min:.1f} us "
              f"({args.repeat} runs of 2000 responses)")
        print(f"speed ratio scipy / flexcrank = {med * 1e6 / fc_us:.0f} from the medians "
              f"({med * 1e3:.1f} ms / {fc_us:.1f} us), {min(runs) * 1e6 / fc_min:.0f} from the minima "
              f"({min(runs) * 1e3:.1f} ms / {fc_min:.1f} us)")
    if args.flexcrank_us:
        print(f"speed ratio scipy / flexcrank (criterion median given) = "
              f"{med * 1e6 / args.flexcrank_us:.0f} ({med * 1e3:.1f} ms / {args.flexcrank_us:.1f} us)")
    return 0


def time_flexcrank(repeat: int, count: int = 2000) -> tuple[float, float] | None:
    """Median and minimum wall time of one paper-rig response (us), examples/response.rs."""
    build = subprocess.run(["cargo", "build", "--release", "--locked", "--quiet", "--example", "response"],
                           cwd=ROOT, check=False)
    if build.returncode != 0:
        return None
    exe = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "release" / "examples" / "response"
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([str(exe), str(count)], cwd=ROOT, check=True, capture_output=True)
        runs.append((time.perf_counter() - t0) / count * 1e6)
    return statistics.median(runs), min(runs)


if __name__ == "__main__":
    sys.exit(main())
