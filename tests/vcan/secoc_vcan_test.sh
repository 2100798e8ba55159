#!/usr/bin/env bash
# SecOC on vcan: a signed drive with both wheels' GYRO_Z doubled for 4 s by an attacker who makes
# CRC and COUNTER right (rimodo inject wheel-slip) is played into vcan0; `rimodo run` with
# [security] require = true drops those frames (it cannot authenticate them), keeps its speed
# right, and signs its own outputs (RIMODO_AUTH on the bus).
# Run through tests/vcan/vcan-run. usage: secoc_vcan_test.sh RIMODO ROOT WORKDIR
set -euo pipefail
rimodo=$1 root=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
sed -e 's/^interfaces = .*/interfaces = ["vcan0"]/' -e 's/^output_interface = .*/output_interface = "vcan0"/' \
    -e 's/^key_file = ""/key_file = "demo"/' -e 's/^require = false/require = true/' \
    "$root/deploy/rimodo.toml" > "$work/secure.toml"
grep -q '^require = true' "$work/secure.toml" && grep -q '^interfaces = \["vcan0"\]' "$work/secure.toml" ||
  { echo "FAIL: could not make the config"; exit 1; }

"$rimodo" sim --scenario husky-straight --seed 11 -o "$work/sim" >/dev/null 2>&1
"$rimodo" inject -f "wheel-slip:wheels@5:4=2" "$work/sim/input.log" -o "$work/forged.log" 2>/dev/null
candump -r 8388608 -L vcan0 > "$work/bus.log" &
candump_pid=$!
"$rimodo" run --config "$work/secure.toml" 2> "$work/rimodo.err" &
rimodo_pid=$!
sleep 0.5
canplayer -I "$work/forged.log" vcan0=can0
sleep 0.3
kill -INT $rimodo_pid
wait $rimodo_pid || { echo "FAIL: rimodo run exited with $? on SIGINT"; cat "$work/rimodo.err"; exit 1; }
kill $candump_pid; wait $candump_pid 2>/dev/null || true

dropped=$(sed -n 's/.*SecOC: [0-9]* authenticator frames out; in: \([0-9]*\) frames dropped unauthenticated.*/\1/p' "$work/rimodo.err" | tail -1)
auth_out=$(grep -c " vcan0 31F#" "$work/bus.log" || true)
speed_out=$(grep -c " vcan0 300#" "$work/bus.log" || true)
"$rimodo" eval --truth "$work/sim/truth.csv" --input "$work/sim/input.log" "$work/bus.log" > "$work/eval.txt"
rmse=$(awk '/speed RMSE/ {print $3}' "$work/eval.txt")
echo "SecOC on vcan: ${dropped:-?} forged wheel frames dropped, RIMODO_AUTH ${auth_out} for RIMODO_SPEED ${speed_out}, speed RMSE ${rmse} m/s"
awk -v d="${dropped:-0}" -v a="$auth_out" -v s="$speed_out" -v r="$rmse" 'BEGIN {
  if (d < 0.9 * 4 * 100 * 2) { print "FAIL: the forged frames were not dropped (" d ")"; exit 1 }
  if (a <= s) { print "FAIL: rimodo did not sign its outputs"; exit 1 }
  if (r == "" || r > 0.05) { print "FAIL: speed RMSE " r " m/s"; exit 1 }
  print "PASS"
}'
