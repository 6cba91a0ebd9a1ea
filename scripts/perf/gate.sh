#!/usr/bin/env bash
# Instruction-count regression gate: runs benches/instructions.rs under callgrind and
# compares with golden/perf/instructions.toml (fails on > 2 % more instructions).
#   scripts/perf/gate.sh            compare (make bench-gate)
#   scripts/perf/gate.sh --mint     re-mint the baseline (make bench-baseline)
# Needs valgrind and gungraun-runner of exactly the version in Cargo.lock
# (scripts/perf/ci.sh installs both). Other options: scripts/perf/gate.py --help.
set -euo pipefail
cd "$(dirname "$0")/../.."
want=$(scripts/perf/runner-version.sh)
command -v valgrind >/dev/null || { echo "gate: valgrind not found (apt-get install valgrind)"; exit 2; }
have=$(gungraun-runner --version 2>/dev/null | awk '{print $2}' || true)
if [[ "$have" != "$want" ]]; then
    echo "gate: gungraun-runner ${have:-not installed}, the benches need $want:"
    echo "      cargo install gungraun-runner --version $want --locked"
    exit 2
fi
exec python3 scripts/perf/gate.py "$@"
