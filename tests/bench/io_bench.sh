#!/usr/bin/env bash
# Throughput of the whole pipeline (issue 7): `rimodo replay` of a one-hour simulated drive with
# both wheel gyros at 1 kHz (accelerometers at 100 Hz, speedometer and compass 50 Hz, GNSS 5 Hz),
# on one core (replay is single-threaded: the fixed-lag smoother solves inline). Prints frames per
# second, wall and CPU time and the peak memory, with the factor graph and without it (what the
# frame path alone costs). Then, unless IO_BENCH_LIVE=0, the live figures (latency, CPU) from
# tests/bench/io_live_bench.sh on vcan. Asserts nothing.
# usage: io_bench.sh BUILD_DIR
set -euo pipefail
build=$1
root=$(cd "$(dirname "$0")/../.." && pwd)
rimodo=$build/bin/rimodo
work=$build/bench-io
mkdir -p "$work"
log=$work/hour/input.log
if [ ! -s "$log" ] || [ "$log" -ot "$rimodo" ]; then
  echo "simulating the one-hour drive (once; kept in $work/hour)..."
  "$rimodo" sim --scenario hour-drive --seed 1 --gyro-rate-hz 1000 --accel-every 10 -o "$work/hour" --iface can0
fi
frames=$(wc -l < "$log")
size_mb=$(du -m "$log" | cut -f1)
# The e2o's wheels (tests/bench/e2o.toml) and the gyros' rate.
# key = value under [section] of a TOML file: after the section's header if the file has one
# (TOML forbids a table twice: tests/bench/e2o.toml has [localization]), else in a new section.
toml_set() {  # file section line
  if grep -q "^\[$2\]" "$1"; then
    awk -v sec="[$2]" -v line="$3" '{ print } $0 == sec { print line }' "$1" > "$1.tmp" && mv "$1.tmp" "$1"
  else
    printf '\n[%s]\n%s\n' "$2" "$3" >> "$1"
  fi
}
e2o() {  # file [localization line]
  cp "$root/tests/bench/e2o.toml" "$1"
  toml_set "$1" sensor "gyro_rate_hz = 1000.0"
  toml_set "$1" localization "$2"
}
e2o "$work/every_fix.toml" "solve_period_s = 0.0"
e2o "$work/every_second.toml" "solve_period_s = 1.0"
e2o "$work/no_graph.toml" "enabled = false"
cat "$log" > /dev/null  # in the page cache for every run

run() {  # label config
  local out t wall user sys rss ev
  out=$( { /usr/bin/time -f "TIME %e %U %S %M" taskset -c 0 "$rimodo" replay --config "$2" "$log" -o "$work/out.log" 2>&1; } | tail -n 2)
  t=$(grep '^TIME' <<<"$out")
  read -r _ wall user sys rss <<<"$t"
  ev=$("$rimodo" eval --truth "$work/hour/truth.csv" "$work/out.log" 2>/dev/null)
  awk -v l="$1" -v f="$frames" -v w="$wall" -v u="$user" -v s="$sys" -v r="$rss" \
      -v sp="$(awk '/speed RMSE/ {print $3}' <<<"$ev")" -v po="$(awk '/position RMSE/ {print $3}' <<<"$ev")" 'BEGIN {
    printf "| %-40s | %9.0f | %6.2f | %6.2f | %5.2f | %7.1f | %6.3f | %6.2f |\n", l, f / w, w, u, s, r / 1024, sp, po
  }'
}
echo
echo "== rimodo replay of a one-hour drive: ${frames} frames (${size_mb} MB of candump -L), one core =="
echo "| pipeline                                 | frames/s  | wall s | user s | sys s | peak MB | speed RMSE m/s | pose RMSE m |"
echo "|---|---|---|---|---|---|---|---|"
run "whole: the graph solved after every fix" "$work/every_fix.toml"
run "whole: the graph solved once a second" "$work/every_second.toml"
run "without the factor graph" "$work/no_graph.toml"
echo "(target, issue 20: >= 1 M frames/s with the default config)"

if [ "${IO_BENCH_LIVE:-1}" != 0 ]; then
  echo
  "$root/tests/vcan/vcan-run" bash "$root/tests/bench/io_live_bench.sh" "$rimodo" "$work/live" "${IO_BENCH_SECONDS:-60}"
fi
