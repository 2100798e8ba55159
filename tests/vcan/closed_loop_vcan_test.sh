#!/usr/bin/env bash
# The loop closed on vcan by three processes (issue 9): `rimodo sim --live` (the DBW car: sensors,
# DBW_STATE, CRUISE_SETPOINT out, DBW commands in), `rimodo run` (the estimator) and `rimodo
# control` (the controllers). Run through tests/vcan/vcan-run.
# usage: closed_loop_vcan_test.sh RIMODO WORKDIR
#   1. cruise at 2 m/s: the car holds the set speed on rimodo's speed, commands enabled to the end;
#   2. the driver's brake: the commands are released at once (within 0.1 s);
#   3. rimodo stopped (its speed goes stale), 4. a RIMODO_SPEED with a bad CRC, 5. a NaN set point:
#      each time the car is stopped within 3 s and control hands back, the reason in control's log.
set -uo pipefail
rimodo=$1
work=$2
root=$(cd "$(dirname "$0")/../.." && pwd)
rm -rf "$work" && mkdir -p "$work"
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null; done; wait 2>/dev/null; pids=(); }
trap cleanup EXIT
fail() { echo "FAIL: $*"; for f in "$work"/*.log "$work"/*.json; do [ -f "$f" ] && { echo "--- $f"; tail -n 20 "$f"; }; done; exit 1; }
field() { sed -nE "s/.*\"$1\": \"?([-0-9.a-z]+)\"?.*/\1/p" "$2"; }
ok() { awk "BEGIN { exit !($*) }"; }

{ cat "$root/tests/bench/e2o.toml"; printf '\n[can]\ninterfaces = ["vcan0"]\noutput_interface = "vcan0"\n'; } > "$work/rimodo.toml"
printf '[can]\ninterfaces = ["vcan0"]\noutput_interface = "vcan0"\n\n[control]\nset_speed_mps = 2.0\n' > "$work/control.toml"

# One run: estimator and controllers in the background, the car in front; $1 names it, the rest
# goes to the simulator. Between runs everything is stopped (a fresh estimator, a fresh controller).
drive() {
  local name=$1; shift
  "$rimodo" run --config "$work/rimodo.toml" > "$work/${name}_run.log" 2>&1 &
  rimodo_pid=$!
  pids+=($rimodo_pid)
  "$rimodo" control --config "$work/control.toml" > "$work/${name}_control.log" 2>&1 &
  pids+=($!)
  sleep 0.5
  "$rimodo" sim --live --iface vcan0 "$@" > "$work/${name}.json" 2> "$work/${name}_sim.log" || fail "$name: sim --live failed"
  cleanup
}

echo "== 1. cruise at 2 m/s for 30 s after engaging =="
drive cruise --set-speed 2 --duration 30
j=$work/cruise.json
echo "   $(cat "$j")"
[ "$(field commanded_at_end "$j")" = true ] || fail "cruise: the commands were released"
ok "$(field speed_rms_error_mps "$j") < 0.1" || fail "cruise: RMS speed error $(field speed_rms_error_mps "$j") m/s"
ok "$(field distance_m "$j") > 45" || fail "cruise: drove only $(field distance_m "$j") m"
grep -q "control: engaged" "$work/cruise_control.log" || fail "cruise: control never engaged"

echo "== 2. the driver brakes 15 s after engaging =="
drive brake --set-speed 2 --duration 20 --inject brake@15
j=$work/brake.json
echo "   $(cat "$j")"
[ "$(field commanded_at_end "$j")" = false ] || fail "brake: still commanded"
ok "$(field released_at_s "$j") >= 15 && $(field released_at_s "$j") < 15.1" || fail "brake: released at $(field released_at_s "$j") s"
grep -q "disengaged: driver brake" "$work/brake_control.log" || fail "brake: no reason logged"

check_stop() {  # name reason
  local j=$work/$1.json
  echo "   $(cat "$j")"
  [ "$(field commanded_at_end "$j")" = false ] || fail "$1: still commanded at the end"
  ok "$(field stopped_after_fault_s "$j") >= 0 && $(field stopped_after_fault_s "$j") < 3" ||
    fail "$1: stopped $(field stopped_after_fault_s "$j") s after the fault"
  grep -q "disengaged: $2" "$work/$1_control.log" || fail "$1: no '$2' in control's log"
}

echo "== 3. rimodo stops 15 s after engaging: its speed goes stale =="
( sleep 20.5; pkill -f "rimodo run --config $work/rimodo.toml" ) &
drive stale --set-speed 2 --duration 22 --fault-at 15
check_stop stale "rimodo input stale"

echo "== 4. a RIMODO_SPEED with a bad CRC 15 s after engaging =="
( sleep 20.5; for _ in 1 2 3; do cansend vcan0 300#0000000000000000; sleep 0.01; done ) &
drive crc --set-speed 2 --duration 22 --fault-at 15
check_stop crc "rimodo input corrupt"

echo "== 5. a NaN set point 15 s after engaging =="
drive nan --set-speed 2 --duration 22 --inject nan@15
check_stop nan "not a number"
echo "PASS: the loop closed on vcan by three processes; every disengagement cause handled"
