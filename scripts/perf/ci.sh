#!/usr/bin/env bash
# CI step of the instruction-count gate (issue 5): installs what the gate needs if it is
# missing (valgrind from Debian, gungraun-runner from crates.io at the version locked in
# Cargo.lock), then runs the gate. Exits non-zero when a kernel regressed by > 2 %.
set -euo pipefail
cd "$(dirname "$0")/../.."
start=$(date +%s)
if ! command -v valgrind >/dev/null; then
    apt-get update -qq && apt-get install -y -qq valgrind >/dev/null
fi
want=$(scripts/perf/runner-version.sh)
have=$(gungraun-runner --version 2>/dev/null | awk '{print $2}' || true)
if [[ "$have" != "$want" ]]; then
    echo "perf: installing gungraun-runner $want"
    cargo install gungraun-runner --version "$want" --locked --quiet
fi
echo "perf: tools ready after $(( $(date +%s) - start )) s ($(valgrind --version), gungraun-runner $want)"
scripts/perf/gate.sh
echo "perf: gate finished after $(( $(date +%s) - start )) s"
