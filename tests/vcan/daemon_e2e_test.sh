#!/usr/bin/env bash
# End to end on vcan: `rimodo run` on vcan0, a simulated drive played into vcan0 in real time with
# canplayer, rimodo's output recorded with candump -L and checked against the truth.
# The daemon runs as systemd would start it (Type=notify, WatchdogSec=1s): NOTIFY_SOCKET is
# NOTIFY_LISTENER's socket, and it must say nothing of READY before its first input, READY=1 once
# after, and WATCHDOG=1 every half second meanwhile.
# Run through tests/vcan/vcan-run. usage: daemon_e2e_test.sh RIMODO WORKDIR NOTIFY_LISTENER
set -euo pipefail
rimodo=$1
work=$2
listener=$3
rm -rf "$work" && mkdir -p "$work"
cat > "$work/rimodo.toml" <<TOML
[can]
interfaces = ["vcan0"]
output_interface = "vcan0"
TOML

"$rimodo" sim --scenario husky-straight --seed 11 -o "$work/sim"
# A large receive buffer (-r, forced as root): under load user-mode Linux is slow to schedule candump.
candump -r 8388608 -L vcan0 > "$work/bus.log" &
candump_pid=$!
socket="@rimodo-notify-$$"
"$listener" "$socket" > "$work/notify.txt" &
listener_pid=$!
sleep 0.1
NOTIFY_SOCKET=$socket WATCHDOG_USEC=1000000 "$rimodo" run --config "$work/rimodo.toml" 2> "$work/rimodo.err" &
rimodo_pid=$!
sleep 1.2
cp "$work/notify.txt" "$work/notify_before.txt"
started=$(date +%s.%N)
canplayer -I "$work/sim/input.log" vcan0=can0
sleep 0.3
kill -INT $rimodo_pid
wait $rimodo_pid || { echo "FAIL: rimodo run exited with $? on SIGINT"; cat "$work/rimodo.err"; exit 1; }
ended=$(date +%s.%N)
kill $candump_pid; wait $candump_pid 2>/dev/null || true
sleep 0.1
kill $listener_pid; wait $listener_pid 2>/dev/null || true
grep -q "signal 2: stopping" "$work/rimodo.err" || { echo "FAIL: no clean stop"; cat "$work/rimodo.err"; exit 1; }

# sd_notify: no READY while no input came, READY=1 once after, the watchdog fed all along.
ready_before=$(grep -c "READY=1" "$work/notify_before.txt" || true)
pings_before=$(grep -c " WATCHDOG=1$" "$work/notify_before.txt" || true)
ready=$(grep -c " READY=1|STATUS=running: first input used" "$work/notify.txt" || true)
pings=$(grep -c " WATCHDOG=1$" "$work/notify.txt" || true)
stopping=$(grep -c " STOPPING=1" "$work/notify.txt" || true)
gap=$(awk '/ WATCHDOG=1$/ { if (last != "" && $1 - last > g) g = $1 - last; last = $1 } END { printf "%.3f", g }' "$work/notify.txt")
echo "sd_notify: before the inputs READY ${ready_before}, WATCHDOG ${pings_before}; in all READY ${ready}, WATCHDOG ${pings} (largest gap ${gap} s), STOPPING ${stopping}"
awk -v rb="$ready_before" -v pb="$pings_before" -v r="$ready" -v p="$pings" -v st="$stopping" -v g="$gap" \
    -v t0="$started" -v t1="$ended" 'BEGIN {
  if (rb != 0) { print "FAIL: READY=1 before any input came"; exit 1 }
  if (pb < 1) { print "FAIL: no WATCHDOG=1 before the inputs (the loop runs)"; exit 1 }
  if (r != 1) { print "FAIL: READY=1 " r " times, not once"; exit 1 }
  if (st != 1) { print "FAIL: STOPPING=1 " st " times"; exit 1 }
  if (p < 0.5 * (t1 - t0 + 1.2) / 0.5) { print "FAIL: " p " WATCHDOG=1 in " (t1 - t0 + 1.2) " s"; exit 1 }
  if (g >= 1.0) { print "FAIL: the watchdog went " g " s unfed (WatchdogSec 1 s)"; exit 1 }
}'

speed_frames=$(grep -c " vcan0 300#" "$work/bus.log" || true)
pose_frames=$(grep -c " vcan0 301##" "$work/bus.log" || true)
status_frames=$(grep -c " vcan0 304#" "$work/bus.log" || true)
duration=$(awk -F, 'NR==2 {a=$1} END {print $1 - a}' "$work/sim/truth.csv")
echo "drive ${duration} s: RIMODO_SPEED ${speed_frames}, RIMODO_POSE ${pose_frames}, RIMODO_STATUS ${status_frames} frames"
awk -v d="$duration" -v s="$speed_frames" -v p="$pose_frames" -v st="$status_frames" 'BEGIN {
  if (s < 0.9 * 100 * d) { print "FAIL: RIMODO_SPEED below 100 Hz"; exit 1 }
  if (p < 0.9 * 50 * d)  { print "FAIL: RIMODO_POSE below 50 Hz"; exit 1 }
  if (st < 0.9 * 40 * d) { print "FAIL: RIMODO_STATUS below 4 pages at 10 Hz"; exit 1 }
}'
"$rimodo" eval --truth "$work/sim/truth.csv" --input "$work/sim/input.log" "$work/bus.log" | tee "$work/eval.txt"

# The daemon must lose nothing on the way: replaying the inputs exactly as they crossed the bus
# (same timestamps) through `rimodo replay` must give the same accuracy as what it published live.
grep -v -E " vcan0 (30[0-4]#|301##)" "$work/bus.log" > "$work/bus_inputs.log"
"$rimodo" replay --config "$work/rimodo.toml" "$work/bus_inputs.log" -o "$work/replayed.log"
sort -s -k1,1 "$work/bus_inputs.log" "$work/replayed.log" > "$work/replayed_bus.log"
"$rimodo" eval --truth "$work/sim/truth.csv" --input "$work/sim/input.log" "$work/replayed_bus.log" | tee "$work/eval_replay.txt"
sent=$(grep -c . "$work/sim/input.log")
seen=$(grep -c . "$work/bus_inputs.log")
live=$(awk '/speed RMSE/ {print $3}' "$work/eval.txt")
replay=$(awk '/speed RMSE/ {print $3}' "$work/eval_replay.txt")
live_pos=$(awk '/final position error/ {print $4}' "$work/eval.txt")
replay_pos=$(awk '/final position error/ {print $4}' "$work/eval_replay.txt")
awk -v l="$live" -v r="$replay" -v lp="$live_pos" -v rp="$replay_pos" -v sent="$sent" -v seen="$seen" 'BEGIN {
  if (l == "" || r == "") { print "FAIL: eval printed no figures"; exit 1 }
  if (l > 0.08) { print "FAIL: live speed RMSE " l " m/s"; exit 1 }
  if (seen < sent) {
    # The recording, not rimodo, lost frames: the replay then sees other inputs than the daemon did.
    print "PASS (live accuracy only): candump recorded " seen " of the " sent " input frames, so live and replay cannot be compared; live speed RMSE " l
    exit 0
  }
  d = l - r; if (d < 0) d = -d
  dp = lp - rp; if (dp < 0) dp = -dp
  if (d > 0.005) { print "FAIL: live speed RMSE " l " differs from replay " r; exit 1 }
  if (dp > 0.05) { print "FAIL: live final position error " lp " differs from replay " rp; exit 1 }
  if (l > 0.08) { print "FAIL: live speed RMSE " l " m/s"; exit 1 }
  print "PASS: live speed RMSE " l " (replay " r "), final position error " lp " m (replay " rp ")"
}'
