#!/usr/bin/env bash
# Instructions per fixed-lag update (issue 20), counted by callgrind: repeatable on a busy machine,
# unlike its milliseconds. Runs localization_timing_bench's BM_FixedLagUpdate (20 s window, 5 Hz
# GNSS, ~100 nodes, after 200 updates filling the window) for each solver, with and without the
# 1 Hz covariance, counting only inside LocalizerSolver::Solve (the update: marginalisation, the
# solve, the covariance), and prints instructions per update and the ratio to Ceres's.
# The window is full only after 200 updates: each variant runs twice, for 100 and for 100 + UPDATES
# updates, and the difference divided by UPDATES is the full window's cost per update.
# usage: solver_instructions.sh BUILD_DIR [UPDATES (default 300)]
set -euo pipefail
build=$1
updates=${2:-300}
bench=$build/bin/localization_timing_bench
command -v valgrind > /dev/null || { echo "solver_instructions: valgrind not installed: skipped"; exit 0; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
total() {  # filter updates -> instructions inside LocalizerSolver::Solve
  RIMODO_BENCH_UPDATES=$2 valgrind --tool=callgrind --callgrind-out-file="$work/cg" \
    --toggle-collect='rimodo::estimator::LocalizerSolver::Solve*' "$bench" --benchmark_filter="$1\$" > /dev/null 2>&1
  awk '/^summary:/ {print $2}' "$work/cg"
}
count() {  # filter -> instructions per update of the full window
  local a b
  a=$(total "$1" 100)
  b=$(total "$1" $((100 + updates)))
  awk -v a="$a" -v b="$b" -v n="$updates" 'BEGIN {printf "%.0f", (b - a) / n}'
}
echo "| fixed-lag update (BM_FixedLagUpdate, $updates updates of the full window) | instructions per update | vs Ceres |"
echo "|---|---|---|"
ceres_cov=$(count 'BM_FixedLagUpdate/1/1/iterations:[0-9]*/manual_time')
ceres_nocov=$(count 'BM_FixedLagUpdate/1/0/iterations:[0-9]*/manual_time')
chain_cov=$(count 'BM_FixedLagUpdate/0/1/iterations:[0-9]*/manual_time')
chain_nocov=$(count 'BM_FixedLagUpdate/0/0/iterations:[0-9]*/manual_time')
row() { awk -v l="$1" -v a="$2" -v b="$3" 'BEGIN {printf "| %s | %.2f M | %.2fx fewer |\n", l, a / 1e6, b / a}'; }
row "Ceres sparse LM (before issue 20), covariance 1 Hz" "$ceres_cov" "$ceres_cov"
row "Ceres sparse LM, no covariance" "$ceres_nocov" "$ceres_nocov"
row "chain LM (default), covariance 1 Hz" "$chain_cov" "$ceres_cov"
row "chain LM, no covariance" "$chain_nocov" "$ceres_nocov"
