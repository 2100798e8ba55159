#!/usr/bin/env bash
# make demo: a simulated Husky drive played in real time into vcan0 (natively or inside
# user-mode Linux), `rimodo run` on it, what rimodo publishes recorded with candump -L, and a
# summary against the simulator's ground truth. usage: demo.sh BUILD_DIR
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
build=$(cd "${1:-$root/build}" && pwd)
rimodo=$build/bin/rimodo
out=$build/demo
scenario=${RIMODO_DEMO_SCENARIO:-husky-short}
rm -rf "$out" && mkdir -p "$out"
start=$(date +%s)

echo "demo: simulating '$scenario' (seed 1)"
"$rimodo" sim --scenario "$scenario" --seed 1 -o "$out/sim" 2> "$out/sim.err" || { cat "$out/sim.err"; exit 1; }
duration=$(awk -F, 'NR==2 {a=$1} END {printf "%.0f", $1 - a}' "$out/sim/truth.csv")
cat > "$out/rimodo.toml" <<TOML
# demo config: everything as deploy/rimodo.toml, on vcan0
[can]
interfaces = ["vcan0"]
output_interface = "vcan0"
TOML

echo "demo: playing the ${duration} s drive into vcan0 in real time, rimodo running on it"
"$root/tests/vcan/vcan-run" bash "$root/tests/demo/demo-bus.sh" "$rimodo" "$out" "$duration"

echo
"$rimodo" eval --truth "$out/sim/truth.csv" --input "$out/sim/input.log" "$out/bus.log" > "$out/eval.txt"
# The verdict side by side: rimodo against the speedometer, the wheel IMUs and the GNSS alone.
bash "$root/tests/demo/side_by_side.sh" "$rimodo" "$out/sim/truth.csv" "$out/sim/input.log" "$out/bus.log" --input |
  tee "$out/summary.txt"
echo
echo "demo: the whole evaluation is in $out/eval.txt"
echo "demo: done in $(( $(date +%s) - start )) s. Logs in $out:"
echo "  sim/input.log   what the sensors sent (candump -L), sim/truth.csv the ground truth"
echo "  bus.log         everything on vcan0 during the drive, rimodo's output included (candump -L)"
echo "  rimodo.log      the daemon's log; summary.txt the figures above, eval.txt all of them"
echo "  decode with:    $rimodo eval --truth $out/sim/truth.csv --input $out/sim/input.log $out/bus.log"
