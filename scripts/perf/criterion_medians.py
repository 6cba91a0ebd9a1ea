#!/usr/bin/env python3
"""Print the median (and its 95 % confidence interval) of every criterion bench from
target/criterion/*/new/estimates.json (run `make bench` first). Honours CARGO_TARGET_DIR.
For the RHS batches also the time per right-hand side (the batch is 1000 calls).

    python3 scripts/perf/criterion_medians.py
"""

import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def fmt(ns: float) -> str:
    for unit, scale in (("s", 1e9), ("ms", 1e6), ("us", 1e3)):
        if ns >= scale:
            return f"{ns / scale:.4g} {unit}"
    return f"{ns:.4g} ns"


def main() -> int:
    base = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target")) / "criterion"
    rows = []
    for est in sorted(base.glob("**/new/estimates.json")):
        bench = json.loads((est.parent / "benchmark.json").read_text())
        med = json.loads(est.read_text())["median"]
        ci = med["confidence_interval"]
        name = bench["full_id"]
        per = f"  ({fmt(med['point_estimate'] / 1000)} per rhs)" if name.startswith("rhs/") else ""
        rows.append((name, med["point_estimate"], ci["lower_bound"], ci["upper_bound"], per))
    if not rows:
        print(f"no criterion results under {base}", file=sys.stderr)
        return 1
    width = max(len(r[0]) for r in rows)
    print(f"{'bench':<{width}}  {'median':>10}  95 % CI")
    for name, m, lo, hi, per in rows:
        print(f"{name:<{width}}  {fmt(m):>10}  [{fmt(lo)}, {fmt(hi)}]{per}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
