#!/usr/bin/env bash
# What a frame costs, in counts (issue 20): the same work (the e2o drive at the nominal input rates
# of tests/bench/io_live_bench.sh, e2o-urban seed 3) as `rimodo replay`, then live as `rimodo run`
# on vcan. Counts, not seconds, so that a change shows on a noisy machine:
#  - instructions per input frame of `rimodo replay` (perf stat -e instructions where the machine
#    has the counter, else valgrind --tool=callgrind): the whole process minus the same process on
#    an empty log (start-up: DBCs, config), and inside Pipeline::Process alone (callgrind only);
#    with the factor graph solved inline after every fix (replay's default) and without the graph;
#  - system calls per input frame of `rimodo replay` (strace -f -c, minus the empty log's);
#  - unless COST_BENCH_LIVE=0, system calls per input frame of `rimodo run` on vcan
#    (tests/bench/cost_live_bench.sh through tests/vcan/vcan-run).
# usage: cost_bench.sh BUILD_DIR [LIVE_SECONDS]; RIMODO=path measures another rimodo binary (an
# older build, to compare) with BUILD_DIR's work files.
# Asserts nothing: it prints figures.
set -euo pipefail
build=$1
live_seconds=${2:-20}
root=$(cd "$(dirname "$0")/../.." && pwd)
rimodo=${RIMODO:-$build/bin/rimodo}
work=$build/bench-cost
mkdir -p "$work"
if [ ! -s "$work/sim/input.log" ]; then
  "$rimodo" sim --scenario e2o-urban --seed 3 -o "$work/sim" --iface vcan0 >/dev/null 2>&1 || { echo "sim failed"; exit 1; }
fi
log=$work/sim/input.log
: > "$work/empty.log"
frames=$(wc -l < "$log")
conf() {  # file [a line for e2o.toml's [localization] table]
  { printf '[can]\ninterfaces = ["vcan0"]\noutput_interface = "vcan0"\n\n'; sed "/^\[localization\]/a $2" "$root/tests/bench/e2o.toml"; } > "$1"
}
conf "$work/graph.toml" "# solved inline after every fix (replay's default)"
conf "$work/no_graph.toml" "enabled = false"
cat "$log" > /dev/null

have_perf=0
if perf stat -x, -e instructions true 2>&1 >/dev/null | grep -q '^[0-9]'; then have_perf=1; fi

# Instructions of one replay: "TOTAL [PROCESS]" (PROCESS: inside Pipeline::Process, callgrind only).
instructions() {  # config log
  if [ "$have_perf" = 1 ]; then
    perf stat -x, -e instructions -o "$work/perf.txt" "$rimodo" replay --config "$1" "$2" -o "$work/out.log" >/dev/null 2>"$work/replay.err" || { cat "$work/replay.err" >&2; exit 1; }
    awk -F, '/instructions/ { print $1 }' "$work/perf.txt"
    return
  fi
  local out=$work/callgrind.out
  valgrind --tool=callgrind --callgrind-out-file="$out" "$rimodo" replay --config "$1" "$2" -o "$work/out.log" >/dev/null 2>"$work/replay.err" || { cat "$work/replay.err" >&2; exit 1; }
  local total process
  total=$(awk '/^summary:/ { print $2 }' "$out")
  # Inclusive cost of Pipeline::Process (every call: one per input frame).
  process=$(callgrind_annotate --inclusive=yes --threshold=100 "$out" 2>/dev/null |
            awk '/rimodo::service::Pipeline::Process\(/ { gsub(/,/, "", $1); print $1; exit }')
  echo "$total ${process:-0}"
}
syscalls() {  # config log -> the number of system calls of the whole process
  strace -f -c -o "$work/strace.txt" "$rimodo" replay --config "$1" "$2" -o "$work/out.log" >/dev/null 2>"$work/replay.err" || { cat "$work/replay.err" >&2; exit 1; }
  awk '$NF == "total" { print $4 }' "$work/strace.txt"
}

echo "== the cost of a frame: e2o-urban seed 3 at the nominal input rates, ${frames} input frames ($(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//'), kernel $(uname -r)) =="
if [ "$have_perf" = 1 ]; then echo "instructions: perf stat -e instructions"; else echo "instructions: valgrind --tool=callgrind (perf has no instructions counter here)"; fi
read -r empty_total _ <<<"$(instructions "$work/graph.toml" "$work/empty.log")"
empty_calls=$(syscalls "$work/graph.toml" "$work/empty.log")
echo "start-up (an empty log): ${empty_total} instructions, ${empty_calls} system calls"
echo "| rimodo replay | instructions per input frame | of which in Pipeline::Process | system calls per input frame |"
echo "|---|---|---|---|"
for c in graph no_graph; do
  read -r total process <<<"$(instructions "$work/$c.toml" "$log")"
  calls=$(syscalls "$work/$c.toml" "$log")
  label=$([ "$c" = graph ] && echo "whole (graph solved inline after every fix)" || echo "without the factor graph")
  awk -v l="$label" -v t="$total" -v e="$empty_total" -v p="$process" -v c="$calls" -v ce="$empty_calls" -v f="$frames" 'BEGIN {
    printf "| %s | %.0f | %s | %.4f |\n", l, (t - e) / f, (p > 0 ? sprintf("%.0f", p / f) : "-"), (c - ce) / f
  }'
done

if [ "${COST_BENCH_LIVE:-1}" != 0 ]; then
  echo
  "$root/tests/vcan/vcan-run" bash "$root/tests/bench/cost_live_bench.sh" "$rimodo" "$work/live" "$log" "$work/graph.toml" "$live_seconds"
fi
