#!/usr/bin/env bash
# `rimodo run` on vcan under load and faults (issue 7). Run through tests/vcan/vcan-run.
# usage: daemon_io_test.sh RIMODO WORKDIR
#   1. Load: cangen at full speed (-g 0) for 10 s on one of rimodo's input ids; rimodo's receive
#      count plus the kernel's drops on its socket equals what candump (same filter) received plus
#      candump's own drops; rimodo's outputs keep their rate meanwhile.
#   2. Faults: the interface set down and up, then deleted and created again; rimodo stays up,
#      reports each outage, and its outputs resume after each.
#   3. Rates, on two interfaces: a simulated drive played in real time, the wheel sensors on vcan0
#      and the car's speedometer on vcan1; over 10 s every output message appears at its configured
#      rate, within 10 %, and the speedometer read on vcan1 is healthy.
# Exits 77 (skipped) when interfaces cannot be created (native host without CAP_NET_ADMIN).
set -uo pipefail
rimodo=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
# candump writes its logs to memory (the guest's own /dev/shm under user-mode Linux; writing
# through to the host file system is slow enough to make candump the bottleneck).
fast=$(mktemp -d /dev/shm/rimodo_io.XXXXXX 2>/dev/null || mktemp -d)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; }
trap 'cleanup; rm -rf "$fast"' EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.err; do echo "--- $f"; tail -n 30 "$f"; done; exit 1; }

# Frames of one id (3 hex digits) in a candump log whose timestamp lies in [from, to).
count_between() {  # log id from to
  awk -v id=" $2#" -v a="$3" -v b="$4" 'index($0, id) { t = substr($1, 2, length($1) - 2) + 0; if (t >= a && t < b) n++ } END { print n + 0 }' "$1"
}
now() { date +%s.%N; }
calc() { awk "BEGIN { printf \"%.6f\", $* }"; }
rimodo_field() {  # err-file iface field-regex: the last counter line's value
  grep -E "$2 \((up|down|gone)\): rx" "$1" | tail -n 1 | sed -E "s/.*$3 ([0-9]+).*/\1/"
}

# ---------------------------------------------------------------------------------------------
echo "== 1. load: cangen -g 0 for 10 s on WHEEL_GYRO_L's id (0x110) =="
cat > "$work/load.toml" <<TOML
[can]
interfaces = ["vcan0"]
output_interface = "vcan0"
TOML
candump -L -d -r 8388608 vcan0,110:7FF > "$fast/load_in.log" 2> "$work/load_candump.err" &
pids+=($!)
candump -L -r 8388608 vcan0,300:7F8 > "$work/load_out.log" 2> "$work/load_candump_out.err" &
pids+=($!)
"$rimodo" run --config "$work/load.toml" 2> "$work/load_rimodo.err" &
rimodo_pid=$!
pids+=($rimodo_pid)
# The flood starts once rimodo reads (its "running" line): frames sent before its socket is open
# never reach it and are no one's drops, so a slow start-up (a busy machine: more than the 1 s
# this waited before) read as thousands of frames lost.
for _ in $(seq 300); do grep -q " running: reading" "$work/load_rimodo.err" 2>/dev/null && break; sleep 0.1; done
grep -q " running: reading" "$work/load_rimodo.err" || fail "rimodo run did not start reading within 30 s"
sleep 0.2
t0=$(now)
timeout 10 cangen vcan0 -g 0 -p 10 -I 110 -L 8 -D r
t1=$(now)
# candump must read everything still queued in its socket before it is stopped.
drained() {
  local size _
  for _ in $(seq 100); do
    size=$(stat -c %s "$fast/load_in.log"); sleep 0.3
    [ "$(stat -c %s "$fast/load_in.log")" = "$size" ] && return 0
  done
}
drained
# A socket learns of drops with the next frame it queues (SO_RXQ_OVFL is a stamp on each frame),
# so drops after the last queued frame of the flood would go unreported: a few slow frames after
# the flood carry the final count to both.
for _ in 1 2 3 4 5; do cansend vcan0 110#00; sleep 0.05; done
drained
cp "$fast/load_in.log" "$work/load_in.log"
kill -INT $rimodo_pid; wait $rimodo_pid || fail "rimodo run exited with $? after the load"
sleep 0.2
for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=()
candump_rx=$(grep -c " vcan0 110#" "$work/load_in.log")
# candump -d prints "DROPCOUNT: dropped N CAN frame(s) on 'vcan0' socket (total drops T)".
candump_drop=$(grep -oE 'total drops [0-9]+' "$work/load_in.log" | tail -n 1 | grep -oE '[0-9]+$')
candump_drop=${candump_drop:-0}
rimodo_rx=$(rimodo_field "$work/load_rimodo.err" vcan0 "rx")
rimodo_kdrop=$(rimodo_field "$work/load_rimodo.err" vcan0 "kernel dropped")
[ -n "$rimodo_rx" ] && [ -n "$rimodo_kdrop" ] || fail "no counter line from rimodo"
bad_crc=$(grep -E "frames in" "$work/load_rimodo.err" | tail -n 1 | sed -E 's/.*bad CRC ([0-9]+).*/\1/')
window=$(calc "$t1 - $t0")
echo "cangen ${window} s: candump received ${candump_rx} (+${candump_drop} dropped by the kernel);" \
     "rimodo received ${rimodo_rx} (+${rimodo_kdrop} dropped by the kernel), ${bad_crc} of them refused for their CRC"
[ "$candump_rx" -gt 10000 ] || fail "cangen made only ${candump_rx} frames"
[ $((rimodo_rx + rimodo_kdrop)) -eq $((candump_rx + candump_drop)) ] ||
  fail "rimodo's received + dropped ($((rimodo_rx + rimodo_kdrop))) != candump's ($((candump_rx + candump_drop)))"
# Random payloads: almost every frame fails its CRC (1 in 256 passes by chance) and is counted.
[ "$bad_crc" -ge $((rimodo_rx * 9 / 10)) ] || fail "only ${bad_crc} of ${rimodo_rx} random frames refused for their CRC"
speed_during=$(count_between "$work/load_out.log" 300 "$t0" "$t1")
rate=$(calc "$speed_during / $window")
printf 'RIMODO_SPEED during the load: %d frames in %.2f s = %.1f Hz (configured 100)\n' "$speed_during" "$window" "$rate"
awk -v r="$rate" 'BEGIN { exit !(r >= 90 && r <= 110) }' || fail "RIMODO_SPEED at ${rate} Hz under load"

# ---------------------------------------------------------------------------------------------
echo "== 2. faults: down/up, then delete/re-create =="
ip link del dev vcan5 2>/dev/null
if ! ip link add dev vcan5 type vcan 2>/dev/null || ! ip link set vcan5 mtu 72 up 2>/dev/null; then
  echo "SKIP: cannot create vcan5 here (needs root or CAP_NET_ADMIN)"; exit 77
fi
cat > "$work/faults.toml" <<TOML
[can]
interfaces = ["vcan5"]
output_interface = "vcan5"
link_check_ms = 50
reopen_backoff_max_ms = 400
TOML
"$rimodo" run --config "$work/faults.toml" 2> "$work/faults_rimodo.err" &
rimodo_pid=$!
pids+=($rimodo_pid)
# candump exits when its interface goes down or away, so each phase has its own.
candump -L vcan5,300:7FF > "$work/faults_a.log" 2>/dev/null &
pids+=($!)
sleep 1
ip link set vcan5 down
t_down=$(now)
sleep 1
ip link set vcan5 up
t_up=$(now)
candump -L vcan5,300:7FF > "$work/faults_b.log" 2>/dev/null &
pids+=($!)
sleep 2
kill -0 $rimodo_pid || fail "rimodo died after down/up"
t_del=$(now)
ip link del dev vcan5
sleep 1
ip link add dev vcan5 type vcan && ip link set vcan5 mtu 72 up
t_new=$(now)
candump -L vcan5,300:7FF > "$work/faults_c.log" 2>/dev/null &
pids+=($!)
sleep 2.5
kill -0 $rimodo_pid || fail "rimodo died after the interface was deleted"
kill -INT $rimodo_pid; wait $rimodo_pid || fail "rimodo run exited with $? after the faults"
sleep 0.2
for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=()
ip link del dev vcan5 2>/dev/null
# Outputs resume within a second (the link is polled every 50 ms here; reopening backs off to
# 400 ms at most): count the second after that.
before=$(count_between "$work/faults_a.log" 300 0 "$t_down")
after_up=$(count_between "$work/faults_b.log" 300 "$(calc "$t_up + 1")" "$(calc "$t_up + 2")")
after_new=$(count_between "$work/faults_c.log" 300 "$(calc "$t_new + 1")" "$(calc "$t_new + 2")")
echo "RIMODO_SPEED frames: before down ${before}, the 2nd second after up ${after_up}, the 2nd second after re-create ${after_new}"
grep -E "vcan5: (link|interface)" "$work/faults_rimodo.err" | sed 's/^/  rimodo: /'
[ "$before" -gt 50 ] || fail "no output before the faults"
[ "$after_up" -ge 80 ] || fail "outputs did not resume after the link came up (${after_up} in 1 s)"
[ "$after_new" -ge 80 ] || fail "outputs did not resume after the interface was created again (${after_new} in 1 s)"
grep -q "vcan5: link down" "$work/faults_rimodo.err" || fail "the outage was not reported"
grep -q "vcan5: interface gone" "$work/faults_rimodo.err" || fail "the deletion was not reported"
[ "$(grep -c "vcan5: link up" "$work/faults_rimodo.err")" -ge 2 ] || fail "the two recoveries were not reported"
outages=$(rimodo_field "$work/faults_rimodo.err" vcan5 "outages")
reopened=$(rimodo_field "$work/faults_rimodo.err" vcan5 "reopened")
dropped_down=$(rimodo_field "$work/faults_rimodo.err" vcan5 "link down")
echo "rimodo counted ${outages} outages, ${reopened} reopen(s), ${dropped_down} outputs not sent while the link was down"
[ "$dropped_down" -gt 100 ] || fail "outputs during the outages were not counted as dropped"
[ "$outages" = 2 ] && [ "$reopened" = 1 ] || fail "expected 2 outages and 1 reopen"

# ---------------------------------------------------------------------------------------------
echo "== 3. rates: a simulated drive in real time on two buses, every output over 10 s =="
"$rimodo" sim --scenario husky-straight --seed 5 -o "$work/sim" 2>/dev/null || fail "sim"
# The car's speedometer (VEHICLE_SPEED, 0x200) on the second bus.
awk '{ if (index($3, "200#") == 1) $2 = "can1"; print }' "$work/sim/input.log" > "$work/sim/two_buses.log"
cat > "$work/two.toml" <<TOML
[can]
interfaces = ["vcan0", "vcan1"]
output_interface = "vcan0"
TOML
candump -L -r 8388608 vcan0,300:7F8 > "$work/rates.log" 2>/dev/null &
pids+=($!)
"$rimodo" run --config "$work/two.toml" 2> "$work/rates_rimodo.err" &
rimodo_pid=$!
pids+=($rimodo_pid)
sleep 0.5
canplayer -I "$work/sim/two_buses.log" vcan0=can0 vcan1=can1 &
pids+=($!)
sleep 1
t0=$(now)
sleep 10
t1=$(now)
kill -INT $rimodo_pid; wait $rimodo_pid || fail "rimodo run exited with $? in the rate run"
sleep 0.2
for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=()
window=$(calc "$t1 - $t0")
rc=0
# id, name, frames per second (RIMODO_STATUS: five pages at 10 Hz)
for spec in "300 RIMODO_SPEED 100" "303 RIMODO_WHEELS 100" "301 RIMODO_POSE 50" "302 RIMODO_POSE_STD 50" \
            "304 RIMODO_STATUS 50" "305 RIMODO_ORIGIN 1"; do
  set -- $spec
  n=$(count_between "$work/rates.log" "$1" "$t0" "$t1")
  rate=$(calc "$n / $window")
  ok=$(awk -v r="$rate" -v w="$3" 'BEGIN { print (r >= 0.9 * w && r <= 1.1 * w) ? "ok" : "OUT OF RANGE" }')
  printf '  %-16s %5d frames in %.2f s = %6.1f Hz (configured %s): %s\n' "$2" "$n" "$window" "$rate" "$3" "$ok"
  [ "$ok" = ok ] || rc=1
done
[ $rc = 0 ] || fail "an output is off its configured rate"
rx1=$(rimodo_field "$work/rates_rimodo.err" vcan1 "rx")
health=$("$rimodo" decode --dbc "$(dirname "$0")/../../dbc/rimodo.dbc" "$work/rates.log" 2>/dev/null |
         grep 'PAGE: 0,' | tail -n 1 | grep -oE "HEALTH_SPEEDOMETER: '[a-z]+'")
echo "  vcan1: rimodo received ${rx1} speedometer frames; last RIMODO_STATUS says ${health}"
[ "${rx1:-0}" -gt 100 ] || fail "nothing received on the second interface"
[ "$health" = "HEALTH_SPEEDOMETER: 'ok'" ] || fail "the speedometer on vcan1 is not healthy (${health})"
echo "PASS"
