#!/usr/bin/env python3
"""What the Python layer costs over the Rust core (`make bench-python`; not in make test).

(a) `flexcrank.responses` of 1,000 designs of the paper rig against the same work from
    Rust, side by side in one run: the criterion bench benches/responses.rs
    (`RigTemplate::responses_into` of the same 1,000 designs, the call `responses`
    makes: each design's rig built from the template, health-checked, simulated in the
    vector lanes and written into one designs x samples array, batches in parallel) on
    a pool of 1 and of 2 threads, and `flexcrank.responses(rig, designs, threads=n)`
    with the same designs (`design(i)` below, the formula of `common::design`). The
    rounds alternate (a criterion run, then the Python calls), and medians are
    compared, so both sides see the same load; everything above the Rust time is the
    binding layer: dict and array conversions, the template, the Ctrl-C checks between
    chunks of 256 designs, the thread pool of the call. For scale, the simulations
    alone (examples/response.rs with FLEXCRANK_BATCH=1: one design's simulators built
    once, no rig building or health check) are shown too.
(b) one `Problem.residuals(x)` call (the paper's (l1, l2) identification: one simulation
    and the weighted residuals against the target) against the same call from Rust and
    against the simulation alone (`examples/residuals.rs`: `Identification::residuals`
    and `Simulator::response` of a prebuilt simulator, in alternating blocks). The
    rounds alternate (the Rust example, then the Python calls) and each side reports
    the minimum over blocks of the block's mean time per call, the same statistic;
    the overhead is the median over rounds of the per-round difference, so that a slow
    spell of a shared machine, which moves both sides of a round, cancels.
(c) SciPy's `solve_ivp(method="DOP853")` on the same reduced model
    (`scripts/peer/scipy_reduced.py`, numpy right-hand side). That peer implements the
    "rigid" geometric stiffening (K_g from the rigid-body axial force), not the preset's
    "nonlinear" one, so this row compares it with flexcrank at `rod.stiffening =
    "rigid"` (same rig otherwise, 3 modes). At the preset's step (Numerov h = 1e-4 s)
    that model is 5.4e-7 m from converged, so flexcrank runs it with 4 substeps
    (2.1e-9 m), and SciPy at the loosest tolerance of a short sweep (atol = 1e-4 rtol m)
    whose max |w_mid| error from a converged flexcrank run (DOPRI5, rtol 1e-12) is no
    larger: matched accuracy.

Times are wall clock. (a) compares medians; (b) and (c) report the best (minimum) of
--repeat rounds, the figure least disturbed by other jobs on a shared machine, with
medians beside them.

    python benches/python/overhead.py [--repeat 7] [--rounds 3] [--only-responses]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import flexcrank

ROOT = Path(__file__).resolve().parents[2]
RIG = ROOT / "experiments" / "rigs" / "paper-rig.toml"
EXPERIMENT = ROOT / "experiments" / "identify" / "paper-lengths.toml"
TARGET = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
RESPONSE = TARGET / "release" / "examples" / "response"
RESIDUALS = TARGET / "release" / "examples" / "residuals"
CARGO = os.environ.get("CARGO", "cargo")
DESIGNS = 1000  # benches/responses.rs DESIGNS
THREADS = (1, 2)


def design(i):
    """Design i, (crank.length, rod.length) in m: benches/common/mod.rs `design`, the
    same floating-point operations."""
    return (0.045 + 0.01 * ((float(i) * 0.6180339887498949) % 1.0),
            0.345 + 0.01 * ((float(i) * 0.7548776662466927) % 1.0))


def criterion_responses():
    """One run of benches/responses.rs: {threads: [seconds per 1,000 designs, one per
    sample]} from criterion's sample.json."""
    subprocess.run([CARGO, "bench", "--locked", "--bench", "responses", "--",
                    "--warm-up-time", "1", "--measurement-time", "3"],
                   cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    out = {}
    for n in THREADS:
        f = TARGET / "criterion" / "responses_1000" / f"threads_{n}" / "new" / "sample.json"
        s = json.loads(f.read_text())
        out[n] = [t * 1e-9 / k for t, k in zip(s["times"], s["iters"])]
    return out


def loadavg():
    return " ".join(f"{x:.2f}" for x in os.getloadavg())


def rounds(f, repeat):
    """Wall times (s) of `repeat` calls of f."""
    out = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return out


def rust_us_per_design(n, batch, *sets):
    """examples/response.rs: best of 5 rounds' time per design (us), one thread."""
    if not RESPONSE.exists():
        sys.exit(f"{RESPONSE} missing: cargo build --release --locked --example response")
    env = dict(os.environ, FLEXCRANK_BATCH="1" if batch else "0")
    r = subprocess.run([str(RESPONSE), str(n), *sets], cwd=ROOT, env=env, capture_output=True,
                       text=True, check=True)
    m = re.search(r"([0-9.]+) us per response", r.stderr)
    return float(m.group(1))


def rust_residuals(n, x):
    """examples/residuals.rs: (Identification::residuals, simulation alone), us per call."""
    if not RESIDUALS.exists():
        sys.exit(f"{RESIDUALS} missing: cargo build --release --locked --example residuals")
    r = subprocess.run([str(RESIDUALS), str(EXPERIMENT), str(n), *map(repr, map(float, x))],
                       cwd=ROOT, capture_output=True, text=True, check=True)
    got = dict(line.split()[:2] for line in r.stdout.splitlines())
    return float(got["residuals"]), float(got["simulation"])


def fmt(times, scale=1e3, unit="ms"):
    return f"{min(times) * scale:.3f} {unit} (median {statistics.median(times) * scale:.3f})"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7,
                    help="calls per figure ((a): Python calls per round; (b), (c): best reported)")
    ap.add_argument("--rounds", type=int, default=3, help="alternating Rust/Python rounds of (a) and (b)")
    ap.add_argument("--only-responses", action="store_true", help="(a) only")
    args = ap.parse_args()
    print(f"machine: {platform.machine()}, {os.cpu_count()} logical cores, "
          f"{platform.python_implementation()} {platform.python_version()}, numpy {np.__version__}, "
          f"flexcrank {flexcrank.__version__}; load average {os.getloadavg()[0]:.2f}")

    # (a) responses of 1,000 designs vs the same work from Rust (benches/responses.rs)
    xs = [design(i) for i in range(DESIGNS)]
    designs = {"crank.length": np.array([x[0] for x in xs]),
               "rod.length": np.array([x[1] for x in xs])}
    flexcrank.responses(RIG, designs, threads=1)  # warm-up (page cache, allocator)
    rust = {n: [] for n in THREADS}
    py = {n: [] for n in THREADS}
    paired = {n: [] for n in THREADS}  # per round: Python median / Rust median
    loads = [loadavg()]
    print(f"\n(a) flexcrank.responses of {DESIGNS} designs of the paper rig (w_mid, 1001 samples each)"
          f" vs the same work from Rust (benches/responses.rs), {args.rounds} alternating rounds")
    for r in range(args.rounds):
        got = criterion_responses()
        for n in THREADS:
            rust[n] += got[n]
            py[n] += rounds(lambda: flexcrank.responses(RIG, designs, threads=n), args.repeat)
            paired[n].append(statistics.median(py[n][-args.repeat:]) / statistics.median(got[n]))
        loads.append(loadavg())
        print(f"  round {r + 1}: " + "; ".join(
            f"threads={n}: Rust {statistics.median(got[n]) * 1e3:.1f} ms,"
            f" Python {statistics.median(py[n][-args.repeat:]) * 1e3:.1f} ms" for n in THREADS)
            + f" (load average {loads[-1]})")
    for n in THREADS:
        rm, pm = statistics.median(rust[n]), statistics.median(py[n])
        print(f"  threads={n}: Rust median {rm * 1e3:.1f} ms ({len(rust[n])} samples, min {min(rust[n]) * 1e3:.1f}),"
              f" flexcrank.responses median {pm * 1e3:.1f} ms ({len(py[n])} calls, min {min(py[n]) * 1e3:.1f}):"
              f" Python / Rust = {pm / rm:.3f} ({pm / rm - 1:+.1%}); median of the rounds' ratios"
              f" {statistics.median(paired[n]):.3f}, of the minima {min(py[n]) / min(rust[n]):.3f}")
    print(f"  load average (1, 5, 15 min) before and after each round: {' | '.join(loads)}")
    n = DESIGNS
    rust_lanes = min(rust_us_per_design(n, True) for _ in range(max(1, args.repeat // 2)))
    print(f"  for scale, the simulations alone (examples/response FLEXCRANK_BATCH=1, lanes, 1 thread,"
          f" no rig building or health check): {rust_lanes:.2f} us per design -> {rust_lanes * n * 1e-3:.1f} ms for {n}")
    if args.only_responses:
        return 0

    # (b) one Problem.residuals call vs the same call from Rust and the simulation alone
    p = flexcrank.Problem(EXPERIMENT)
    x = np.array([0.0458, 0.3544])
    calls, blocks = 300, 7  # examples/residuals.rs: ROUNDS blocks of N calls

    def py_block_min():
        best = float("inf")
        for _ in range(blocks):
            t = time.perf_counter()
            for _ in range(calls):
                p.residuals(x)
            best = min(best, (time.perf_counter() - t) / calls)
        return best * 1e6

    print("\n(b) the (l1, l2) identification problem, one design, "
          f"{args.rounds} alternating rounds (minimum over {blocks} blocks of {calls} calls)")
    binding, building = [], []
    for r in range(args.rounds):
        rs, sim = rust_residuals(calls, x)
        py_us = py_block_min()
        binding.append(py_us - rs)
        building.append(rs - sim)
        print(f"  round {r + 1}: simulation alone {sim:.2f} us, Identification::residuals (Rust) {rs:.2f} us,"
              f" Problem.residuals {py_us:.2f} us (load average {loadavg()})")
    print(f"  Problem.residuals over the same call from Rust: median {statistics.median(binding):+.2f} us"
          f" (rounds {', '.join(f'{b:+.2f}' for b in binding)})")
    print(f"  Rust call over the simulation alone (rig for the design, model building, misfit):"
          f" median {statistics.median(building):+.2f} us")
    print(f"  Problem.residuals over the simulation alone: median"
          f" {statistics.median(b + c for b, c in zip(binding, building)):+.2f} us")
    cost = [t / calls for t in rounds(lambda: [p.cost(x) for _ in range(calls)], args.repeat)]
    xs = np.tile(x, (n, 1))
    batch = [t / n for t in rounds(lambda: p.residuals_batch(xs, threads=1), args.repeat)]
    print(f"  Problem.cost(x):      {fmt(cost, 1e6, 'us')}")
    print(f"  Problem.residuals_batch of {n} rows, threads=1: {fmt(batch, 1e6, 'us')} per row"
          f" (lanes; Rust lanes {rust_lanes:.2f} us)")

    # (c) SciPy DOP853 on the same model (rigid stiffening)
    sys.path.insert(0, str(ROOT / "scripts" / "peer"))
    try:
        import scipy
        from scipy_reduced import ReducedModel, load_rig, simulate
    except ImportError as e:  # scipy or tomllib (Python < 3.11) missing
        print(f"\n(c) skipped: {e}")
        return 0
    rig = load_rig(RIG)
    rig["rod"]["stiffening"] = "rigid"
    model = ReducedModel(rig)
    sets = {"rod.stiffening": "rigid", "simulation.substeps": 4}
    ref = flexcrank.simulate(RIG, set={"rod.stiffening": "rigid", "simulation.integrator": "dopri5",
                                       "simulation.rtol": 1e-12, "simulation.atol": 1e-16})["w_mid"]
    fc = flexcrank.simulate(RIG, set=sets)
    fc_err = float(np.max(np.abs(fc["w_mid"] - ref)))
    # SciPy's loosest tolerance (atol = 1e-4 rtol m, as SCIPY.md) within flexcrank's error
    for rtol in (3.2e-4, 1e-4, 3.2e-5, 1e-5, 3.2e-6, 1e-6):
        atol = rtol * 1e-4
        _, w_sp, nfev = simulate(model, rig, rtol, atol)
        sp_err = float(np.max(np.abs(w_sp - ref)))
        if sp_err <= fc_err:
            break
    sp = rounds(lambda: simulate(model, rig, rtol, atol), max(3, args.repeat // 2))
    rust_rigid = min(rust_us_per_design(2000, False, *(f"{k}={v}" for k, v in sets.items()))
                     for _ in range(max(1, args.repeat // 2)))
    one = rounds(lambda: flexcrank.simulate(RIG, set=sets), args.repeat)
    print(f"\n(c) the reduced model with rigid stiffening ({model.n} modes), scipy {scipy.__version__};"
          f" errors are max |w_mid - converged flexcrank (DOPRI5 rtol 1e-12)|")
    print(f"  flexcrank {sets} (Numerov, h = 2.5e-5 s), Rust (examples/response):"
          f" {rust_rigid:.2f} us, error {fc_err:.2e} m")
    print(f"  flexcrank.simulate of it (the whole trajectory, every column, as arrays): {fmt(one, 1e6, 'us')}")
    print(f"  SciPy solve_ivp DOP853, loosest rtol within that error: rtol {rtol:g} atol {atol:g}:"
          f" {fmt(sp)}, {nfev} rhs, error {sp_err:.2e} m")
    print(f"  SciPy / Rust: {min(sp) * 1e6 / rust_rigid:.0f}x; SciPy / flexcrank.simulate:"
          f" {min(sp) / min(one):.0f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
