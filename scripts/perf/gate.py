#!/usr/bin/env python3
"""Instruction-count regression gate (issue 5).

Runs the gungraun benches (benches/instructions.rs) under callgrind, reads each kernel's
instruction count (callgrind `Ir`) and compares it with the committed baseline
golden/perf/instructions.toml. Exits 1 when any kernel needs more than THRESHOLD % more
instructions than its baseline (default 2 %), when a kernel is missing on either side,
or when the benches fail; 0 otherwise. Always prints a table:

    kernel  baseline  now  change %  verdict

    scripts/perf/gate.py                 # run and compare (what CI does)
    scripts/perf/gate.py --mint          # run and rewrite the baseline (make bench-baseline)
    scripts/perf/gate.py --from FILE     # compare a saved `--output-format=json` run
    FLEXCRANK_PERF_SLOWDOWN=1 scripts/perf/gate.py   # deliberate ~5 % slow-down: must fail

Counts are deterministic for a given binary: the same build gives the same counts to
within 1e-5 (the GA kernels vary by a few hundred instructions because the GA's cache is
a std HashMap with a per-process random hash seed; every other kernel is exact). They do
depend on the compiler, the valgrind version and the processor (glibc picks libm variants
by CPU features): the baseline records these (`[environment]`) and the code commit it
counted (`[minted] commit`). When this machine's environment differs, the gate compares
like with like: it builds the minted commit in a temporary `git worktree`, counts it
here, and compares the current counts against those (a verdict is then a ratio measured
in one run, on one machine); `--reference` forces that path.
Standard library only (Python >= 3.11 for tomllib).
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
BASELINE = ROOT / "golden" / "perf" / "instructions.toml"
BENCH = "instructions"
SLOWDOWN = "FLEXCRANK_PERF_SLOWDOWN"
# Target directory of the reference builds (kept between runs, so CI can cache it apart
# from the main build: sharing `target/` would overwrite target/release/flexcrank).
REFERENCE_TARGET = ROOT / "target" / "perf-reference"

# What each kernel is (benches/common/mod.rs has the details), for the baseline file.
DESCRIPTIONS = {
    "rhs_augmented_paper/augmented_paper_rig_5": "1000 x Augmented<5,10>::rhs, paper rig (formulation = augmented)",
    "rhs_augmented_simeon/augmented_simeon_7": "1000 x Augmented<7,14>::rhs, Simeon preset",
    "rhs_reduced_paper/reduced_paper_rig_2": "1000 x Reduced<2,4>::rhs, paper rig",
    "rhs_tabulated_paper/tabulated_paper_rig_2": "1000 x Tabulated<2,4>::rhs (the reduced model's RK4 path), paper rig",
    "response/rigid_2": "Simulator::response(), paper rig, rigid stiffening, 2 modes (Numerov h = 5e-5 s)",
    "response/nonlinear_2": "Simulator::response(), paper rig, nonlinear, 2 modes (fitted IMEX Numerov h = 1e-4 s)",
    "response/nonlinear_3": "Simulator::response(), paper rig, nonlinear, 3 modes (fitted IMEX Numerov h = 1e-4 s)",
    "response/nonlinear_4": "Simulator::response(), paper rig, nonlinear, 4 modes (fitted IMEX Numerov h = 1e-4 s)",
    "run/simeon_to_0_1": "Simulator::run(), Simeon preset to t = 0.1 (DOPRI5 rtol 1e-11)",
    "ga/generation_20": "one GA generation: Evaluator::evaluate of reduced-20x250's 20 Table I chromosomes (rigid stiffening, 2 modes)",
    "ga/generation_20_nonlinear_3": "the same generation with the nonlinear model, 3 modes (fitted IMEX Numerov h = 1e-4 s)",
    "scenario/reduced_10x50": "synth::run of experiments/paper/reduced-10x50.toml (seed 1; rigid stiffening, 2 modes)",
    "scenario/reduced_20x250": "synth::run of experiments/paper/reduced-20x250.toml (seed 4; rigid stiffening, 2 modes)",
}


def command_output(cmd: list[str]) -> str:
    try:
        return subprocess.run(cmd, capture_output=True, text=True, check=False).stdout.strip()
    except OSError:
        return "not found"


def environment() -> dict[str, str]:
    """What the counts depend on besides the code."""
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {
        "rustc": command_output(["rustc", "--version"]),
        "valgrind": command_output(["valgrind", "--version"]),
        "gungraun_runner": command_output(["gungraun-runner", "--version"]),
        "cpu": cpu,
        "machine": platform.machine(),
    }


def run_benches(extra_cargo: list[str], cwd: Path = ROOT, env: dict[str, str] | None = None) -> str:
    """`cargo bench --bench instructions -- --output-format=json` in `cwd`; returns its stdout."""
    cmd = ["cargo", "bench", "--locked", *extra_cargo, "--bench", BENCH, "--", "--output-format=json"]
    print(f"+ (in {cwd}) " + " ".join(cmd), file=sys.stderr, flush=True)
    proc = subprocess.run(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, text=True, check=False)
    if proc.returncode != 0:
        sys.stderr.write(proc.stdout)
        raise SystemExit(f"gate: the benches failed (exit code {proc.returncode})")
    return proc.stdout


def first_int(metric: dict) -> int:
    """The new value of a gungraun metric: {"metrics": {"Both"|"Left": [{"Int": n}, ...]}}."""
    values = metric["metrics"]
    for side in ("Both", "Left"):
        if side in values:
            v = values[side]
            v = v[0] if isinstance(v, list) else v
            return int(v["Int"])
    raise ValueError(f"no current value in {metric}")


def parse(output: str) -> dict[str, int]:
    """Kernel name (function/id) -> instruction count from gungraun's JSON lines."""
    counts: dict[str, int] = {}
    for line in output.splitlines():
        line = line.strip()
        if not line.startswith("{"):
            continue
        d = json.loads(line)
        name = f"{d['function_name']}/{d['id']}"
        callgrind = [p for p in d["profiles"] if p.get("tool") == "Callgrind"] or d["profiles"]
        summary = callgrind[0]["summaries"]["total"]["summary"]["Callgrind"]
        counts[name] = first_int(summary["Ir"])
    if not counts:
        raise SystemExit("gate: no benchmark results in the output")
    return counts


def read_baseline(path: Path) -> tuple[dict[str, int], dict, str | None]:
    """Counts, environment and the code commit they were minted on (None if not recorded)."""
    with path.open("rb") as f:
        data = tomllib.load(f)
    counts = {k: int(v) for k, v in data["instructions"].items()}
    return counts, data.get("environment", {}), data.get("minted", {}).get("commit")


def git(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=cwd, capture_output=True, text=True, check=False)


def code_commit() -> str:
    """The commit whose code a mint counts: HEAD, with a clean tree apart from the
    baseline file itself (that file is committed afterwards, in a child of this commit)."""
    head = git("rev-parse", "HEAD")
    if head.returncode != 0:
        raise SystemExit("gate: --mint needs a git checkout (the baseline records the code commit)")
    dirty = [line for line in git("status", "--porcelain", "--untracked-files=no").stdout.splitlines()
             if not line.endswith(str(BASELINE.relative_to(ROOT)))]
    if dirty:
        raise SystemExit("gate: refusing to mint on a modified tree (commit the code first, so that "
                         "the baseline can name the commit it counts):\n  " + "\n  ".join(dirty))
    return head.stdout.strip()


def write_baseline(path: Path, counts: dict[str, int], env: dict[str, str], commit: str) -> None:
    lines = [
        "# Instruction counts (callgrind Ir) of the kernels in benches/instructions.rs: the",
        "# baseline of the CI regression gate (scripts/perf/gate.py fails on > 2 % more).",
        "# Minted by `make bench-baseline` after an intended change; review the diff.",
        "",
        "[minted]  # the code commit counted (this file is committed in a later commit)",
        f"commit = {json.dumps(commit)}",
        f"date = {json.dumps(dt.datetime.now(dt.timezone.utc).strftime('%Y-%m-%d %H:%M UTC'))}",
        "",
        "[environment]  # what the counts depend on besides the code: if it differs, the gate",
        "               # counts the minted commit on this machine and compares with that",
    ]
    lines += [f"{k} = {json.dumps(v)}" for k, v in env.items()]
    lines += ["", "[instructions]"]
    for name, n in counts.items():
        desc = DESCRIPTIONS.get(name, "")
        lines.append(f'"{name}" = {n}' + (f"  # {desc}" if desc else ""))
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text("\n".join(lines) + "\n")


def reference_counts(commit: str, extra_cargo: list[str]) -> dict[str, int]:
    """Count the minted commit on this machine: build it in a temporary git worktree (its
    own benches, its own Cargo.lock) without the slow-down switch, run its gungraun benches."""
    if git("cat-file", "-e", f"{commit}^{{commit}}").returncode != 0:
        raise SystemExit(f"gate: the baseline's commit {commit} is not in this clone "
                         f"(fetch it, e.g. `git fetch origin {commit}`, or fetch full history)")
    tmp = Path(tempfile.mkdtemp(prefix="flexcrank-perf-ref-"))
    tree = tmp / "tree"
    added = git("worktree", "add", "--detach", str(tree), commit)
    if added.returncode != 0:
        shutil.rmtree(tmp, ignore_errors=True)
        raise SystemExit(f"gate: git worktree add failed: {added.stderr.strip()}")
    env = {k: v for k, v in os.environ.items() if k != SLOWDOWN}
    env["CARGO_TARGET_DIR"] = str(REFERENCE_TARGET)
    try:
        start = time.monotonic()
        counts = parse(run_benches(extra_cargo, cwd=tree, env=env))
        print(f"gate: counted the baseline's commit {commit[:12]} on this machine "
              f"in {time.monotonic() - start:.0f} s (build included)")
        return counts
    finally:
        git("worktree", "remove", "--force", str(tree))
        shutil.rmtree(tmp, ignore_errors=True)


def compare(base: dict[str, int], now: dict[str, int], threshold: float) -> bool:
    names = list(base) + [n for n in now if n not in base]
    width = max(len(n) for n in names)
    header = f"{'kernel':<{width}}  {'baseline':>14}  {'now':>14}  {'change %':>9}  verdict"
    print(header)
    print("-" * len(header))
    ok = True
    for name in names:
        b, n = base.get(name), now.get(name)
        if b is None or n is None:
            verdict = "NEW (not in baseline: re-mint)" if b is None else "MISSING (not run)"
            ok = False
            print(f"{name:<{width}}  {b if b is not None else '-':>14}  {n if n is not None else '-':>14}  {'-':>9}  {verdict}")
            continue
        change = 100.0 * (n - b) / b
        if change > threshold:
            verdict, ok = f"REGRESSION (> +{threshold:g} %)", False
        elif change < -threshold:
            verdict = "faster (re-mint to lock it in)"
        else:
            verdict = "ok"
        print(f"{name:<{width}}  {b:>14}  {n:>14}  {change:>+9.4f}  {verdict}")
    return ok


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mint", action="store_true", help="rewrite the baseline from this run")
    ap.add_argument("--baseline", type=Path, default=BASELINE)
    ap.add_argument("--threshold", type=float, default=2.0, help="allowed increase in %% (default 2)")
    ap.add_argument("--from", dest="from_file", type=Path, help="compare a saved JSON run instead of running")
    ap.add_argument("--save", type=Path, help="also save the raw JSON lines of this run")
    ap.add_argument("--reference", action="store_true",
                    help="count the baseline's commit on this machine and compare with that, "
                         "even if the environment matches the baseline's")
    ap.add_argument("cargo_args", nargs="*", help="extra arguments for cargo bench (before --bench)")
    args = ap.parse_args()

    start = time.monotonic()
    slowed = os.environ.get("FLEXCRANK_PERF_SLOWDOWN", "") not in ("", "0")
    if args.mint and slowed:
        raise SystemExit("gate: refusing to mint a baseline with FLEXCRANK_PERF_SLOWDOWN set")
    commit = code_commit() if args.mint else ""
    output = args.from_file.read_text() if args.from_file else run_benches(args.cargo_args)
    if args.save:
        args.save.write_text(output)
    now = parse(output)
    env = environment()
    if args.mint:
        write_baseline(args.baseline, now, env, commit)
        print(f"gate: wrote {len(now)} kernels to {args.baseline.relative_to(ROOT)}")
        for name, n in now.items():
            print(f"  {name} = {n}")
        return 0

    base, base_env, base_commit = read_baseline(args.baseline)
    differs = [k for k, v in base_env.items() if env.get(k) != v]
    for key in differs:
        print(f"gate: {key} is {env.get(key)!r}, the baseline was minted with {base_env[key]!r}")
    if differs or args.reference:
        if base_commit is None:
            raise SystemExit("gate: the environment differs and the baseline records no commit "
                             "to count here: re-mint (`make bench-baseline`)")
        why = "forced (--reference)" if not differs else "the environment differs"
        print(f"gate: {why}: comparing with the baseline's commit {base_commit[:12]} counted here")
        base = reference_counts(base_commit, args.cargo_args)
    if slowed:
        print("gate: FLEXCRANK_PERF_SLOWDOWN is set: every kernel does ~5 % extra work; this run must fail")
    ok = compare(base, now, args.threshold)
    elapsed = time.monotonic() - start
    verdict = "passed" if ok else "FAILED"
    print(f"gate: {verdict}: {len(now)} kernels, threshold +{args.threshold:g} %, {elapsed:.0f} s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
