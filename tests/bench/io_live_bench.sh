#!/usr/bin/env bash
# Latency and CPU of `rimodo run` on vcan (issue 7). Run through tests/vcan/vcan-run.
# usage: io_live_bench.sh RIMODO WORKDIR [SECONDS]
# A simulated e2o drive at the nominal input rates (two wheel gyros and accelerometers at 200 Hz,
# speedometer and compass at 50 Hz, GNSS at 5 Hz) is played in real time with canplayer while
# `rimodo run` handles it and candump -L records the bus. Prints:
#  - latency: for each RIMODO_SPEED frame, its kernel timestamp minus that of the last input frame
#    before it (the frame it went out with), both as candump saw them on the same vcan: median,
#    p90, p99, max;
#  - CPU: rimodo's user and system time over SECONDS (from /proc/PID/stat), as % of one core.
# Asserts nothing: it prints figures.
set -uo pipefail
rimodo=$1
work=$2
seconds=${3:-60}
rm -rf "$work" && mkdir -p "$work"
fast=$(mktemp -d /dev/shm/rimodo_bench.XXXXXX 2>/dev/null || mktemp -d)
pids=()
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; rm -rf "$fast"' EXIT

{ printf '[can]\ninterfaces = ["vcan0"]\noutput_interface = "vcan0"\n\n'; cat "$(dirname "$0")/e2o.toml"; } > "$work/rimodo.toml"
"$rimodo" sim --scenario e2o-urban --seed 3 -o "$work/sim" --iface vcan0 2>/dev/null || { echo "sim failed"; exit 1; }
candump -L -r 33554432 vcan0 > "$fast/bus.log" 2>/dev/null &
pids+=($!)
"$rimodo" run --config "$work/rimodo.toml" 2> "$work/rimodo.err" &
rimodo_pid=$!
pids+=($rimodo_pid)
sleep 0.5
canplayer -I "$work/sim/input.log" &
pids+=($!)
sleep 2
ticks() { awk '{ print $14 + $15, $14, $15 }' "/proc/$1/stat"; }
read -r cpu0 user0 sys0 < <(ticks $rimodo_pid)
t0=$(date +%s.%N)
sleep "$seconds"
read -r cpu1 user1 sys1 < <(ticks $rimodo_pid)
t1=$(date +%s.%N)
hz=$(getconf CLK_TCK)
kill -INT $rimodo_pid; wait $rimodo_pid
for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=()
cp "$fast/bus.log" "$work/bus.log"

echo "== rimodo run on vcan (kernel $(uname -r), $(grep -m1 -E '^(model name|vendor_id)' /proc/cpuinfo | cut -d: -f2- | sed 's/^ *//')), e2o-urban at the nominal input rates =="
awk -v c0="$cpu0" -v c1="$cpu1" -v u0="$user0" -v u1="$user1" -v s0="$sys0" -v s1="$sys1" -v a="$t0" -v b="$t1" -v hz="$hz" 'BEGIN {
  w = b - a
  printf "CPU over %.1f s: user %.2f s + sys %.2f s = %.2f %% of one core\n", w, (u1 - u0) / hz, (s1 - s0) / hz, 100 * (c1 - c0) / hz / w
}'
# Inputs are every id below 0x300 (rimodo's own messages are 0x300..0x305).
# (mawk has no strtonum: the id's hex digits by hand)
hexid='function hex(s,  i, v) { v = 0; for (i = 1; i <= length(s); i++) v = v * 16 + index("0123456789ABCDEF", toupper(substr(s, i, 1))) - 1; return v }'
awk "$hexid"'{
  t = substr($1, 2, length($1) - 2) + 0
  split($3, f, "#"); id = hex(f[1])
  if (id < 768) { last_in = t; n_in++ }
  else if (id == 768 && last_in > 0) { printf "%.1f\n", (t - last_in) * 1e6 }
}' "$work/bus.log" | sort -n > "$work/latency_us.txt"
n=$(wc -l < "$work/latency_us.txt")
inputs=$(awk "$hexid"'{ split($3, f, "#"); if (hex(f[1]) < 768) n++ } END { print n + 0 }' "$work/bus.log")
if [ "$n" -eq 0 ]; then echo "no RIMODO_SPEED frames recorded"; exit 1; fi
pick() { sed -n "$(awk -v n="$n" -v q="$1" 'BEGIN { i = int(q * n + 0.5); if (i < 1) i = 1; if (i > n) i = n; print i }')p" "$work/latency_us.txt"; }
echo "latency, last input frame -> RIMODO_SPEED (kernel stamps, ${n} frames, ${inputs} input frames):"
echo "  median $(pick 0.5) us, p90 $(pick 0.9) us, p99 $(pick 0.99) us, max $(tail -n 1 "$work/latency_us.txt") us"
grep -E "vcan0 \((up|down|gone)\): rx" "$work/rimodo.err" | tail -n 1 | sed 's/^.*info /rimodo: /'
