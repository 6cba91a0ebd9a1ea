#!/usr/bin/env bash
# The gungraun version locked in Cargo.lock (the runner binary must match it exactly).
set -euo pipefail
cd "$(dirname "$0")/../.."
awk '$0 == "name = \"gungraun\"" { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock
