#!/usr/bin/env bash
# Runs every benchmark executable of a build tree. Benchmarks print figures; they never fail
# on a time.
set -euo pipefail
build=${1:-build}
for b in "$build"/bench/bench_*; do
  [[ -x "$b" ]] || continue
  echo "== $(basename "$b")"
  "$b" --benchmark_counters_tabular=true
done
