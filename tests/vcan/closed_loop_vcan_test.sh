#!/usr/bin/env bash
# The loop closed on vcan by three processes (issue 9): `rimodo sim --live` (the DBW car: sensors,
# DBW_STATE, CRUISE_SETPOINT out, DBW commands in), `rimodo run` (the estimator) and `rimodo
# control` (the controllers). Run through tests/vcan/vcan-run.
# usage: closed_loop_vcan_test.sh RIMODO WORKDIR
#   1. cruise at 2 m/s: the car holds the set speed on rimodo's speed, commands enabled to the end;
#   2. the driver's brake: the commands are released at once (within 0.1 s);
#   3. rimodo stopped (its speed goes stale), 4. a RIMODO_SPEED with a bad CRC, 5. a NaN set point:
#      each time the car is stopped within 3 s and control hands back, the reason in control's log;
#   6. the left and right wheel frames swapped 15 s after engaging (the car's sensors, re-signed):
#      rimodo excludes both wheels at once and its speed comes from the speedometer alone (control:
#      limited); within seconds it withdraws the speed (SPEED_STD_MPS up, or SOURCE none / STATE
#      fault once the GNSS course shows the sign wrong) and control ramps down or hands back, the
#      reason in its log, the car never faster than the set speed;
#   7. the left gyro reads 0 rad/s 15 s after engaging: rimodo excludes the left wheel and its speed
#      stays VALID from the right wheel and the speedometer (SOURCE one_wheel_fused): control keeps
#      the set speed on it, by design (a cross-checked source; issue 16: one wheel lost, speed available).
#   8. SecOC (issue 18's spoofer): rimodo signs its outputs, control requires them authenticated;
#      15 s after engaging rimodo is killed and a spoofer plays RIMODO_SPEED at 1 m/s and
#      RIMODO_STATUS with CRC and COUNTER right but no RIMODO_AUTH: control hands back within 3 s.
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
# control.max_dbw_age_s 0.5 and max_input_age_s 0.3 (not 0.1): in user-mode Linux (one CPU) on a
# loaded host a process can stall for more than 100 ms (seen: "ramping down: DBW state stale" and
# "rimodo input stale" on clean drives while other builds ran); these cases test the causes, not
# the ages' margins (case 3 still needs its stale speed noticed and the car stopped within 3 s).
printf '[can]\ninterfaces = ["vcan0"]\noutput_interface = "vcan0"\n\n[control]\nset_speed_mps = 2.0\nmax_dbw_age_s = 0.5\nmax_input_age_s = 0.3\n' > "$work/control.toml"

# One run: estimator and controllers in the background, the car in front; $1 names it, the rest
# goes to the simulator. Between runs everything is stopped (a fresh estimator, a fresh controller).
drive() {
  local name=$1; shift
  "$rimodo" run --config "${run_config:-$work/rimodo.toml}" > "$work/${name}_run.log" 2>&1 &
  rimodo_pid=$!
  pids+=($rimodo_pid)
  "$rimodo" control --config "${control_config:-$work/control.toml}" > "$work/${name}_control.log" 2>&1 &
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
# The rimodo frames of a run as `rimodo decode --json` lines: SOURCE and VALID of RIMODO_SPEED a
# second (100 frames) before the record's end (clear of the inputs stopping at the car's end), and
# whether a RIMODO_STATUS page 0 said SPEED_FAULT $2.
last_speed() { grep '"RIMODO_SPEED"' "$1" | tail -n 100 | head -n 1 | sed -nE 's/.*"SOURCE":([0-9]+),"VALID":([0-9]+).*/\1 \2/p'; }
said_fault() { grep -qE "\"RIMODO_STATUS\".*\"SPEED_FAULT\":$2[,}]" "$1"; }
# As drive, with rimodo's RIMODO_SPEED (0x300) and RIMODO_STATUS (0x304) recorded and decoded
# (candump first in pids: cleanup stops it first, as the car ends).
drive_recorded() {
  local name=$1
  candump -L vcan0,300:7FF,304:7FF > "$work/${name}_rimodo.log" 2>/dev/null &
  local dump=$!
  pids+=($dump)
  drive "$@"
  "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" --json --no-choices "$work/${name}_rimodo.log" > "$work/${name}_rimodo.json" 2>/dev/null
}

echo "== 6. the left and right wheel frames swapped 15 s after engaging =="
drive_recorded swap --set-speed 2 --duration 30 --inject swap-wheels@15
j=$work/swap.json
echo "   $(cat "$j")"
ok "$(field sensor_frames_changed "$j") > 1000" || fail "swap: the frames were not swapped"
grep -q "integrity: both wheels excluded" "$work/swap_run.log" || fail "swap: rimodo did not exclude the wheels"
said_fault "$work/swap_rimodo.json" 3 || fail "swap: no RIMODO_STATUS SPEED_FAULT both_wheels_excluded"
grep -qE '"SOURCE":2,"VALID":1,"SPEED_MPS":[1-9]' "$work/swap_rimodo.json" || fail "swap: rimodo never moved on to the speedometer"
grep -q "control: limited: rimodo speed from one sensor only" "$work/swap_control.log" || fail "swap: control not limited on the speedometer"
[ "$(field commanded_at_end "$j")" = false ] || fail "swap: still commanded at the end"
ok "$(field released_at_s "$j") >= 15" || fail "swap: released at $(field released_at_s "$j") s, before the swap"
grep -qE "disengaged: rimodo (speed has no source|STATE fault|speed too uncertain|input invalid)" "$work/swap_control.log" ||
  fail "swap: no hand back or ramp's end for rimodo's speed in control's log"
ok "$(field max_speed_after_fault_mps "$j") < 2.3" || fail "swap: $(field max_speed_after_fault_mps "$j") m/s after the swap"

echo "== 7. the left gyro reads 0 rad/s from 15 s after engaging =="
drive_recorded gyro --set-speed 2 --duration 22 --inject gyro-zero:left@15
j=$work/gyro.json
echo "   $(cat "$j")"
ok "$(field sensor_frames_changed "$j") > 1000" || fail "gyro: the gyro frames were not changed"
grep -q "integrity: left wheel excluded" "$work/gyro_run.log" || fail "gyro: rimodo did not exclude the left wheel"
said_fault "$work/gyro_rimodo.json" 1 || fail "gyro: no RIMODO_STATUS SPEED_FAULT left_wheel_excluded"
[ "$(last_speed "$work/gyro_rimodo.json")" = "4 1" ] ||
  fail "gyro: rimodo's last speed SOURCE/VALID $(last_speed "$work/gyro_rimodo.json") (want one_wheel_fused, VALID)"
[ "$(field commanded_at_end "$j")" = true ] || fail "gyro: the commands were released"
# (the DBW state goes stale as the car stops at the end: only rimodo's reasons count)
if grep -qE "(disengaged|ramping down): rimodo" "$work/gyro_control.log"; then fail "gyro: control ended or ramped down"; fi
ok "$(field speed_rms_error_after_fault_mps "$j") >= 0 && $(field speed_rms_error_after_fault_mps "$j") < 0.1" ||
  fail "gyro: RMS speed error $(field speed_rms_error_after_fault_mps "$j") m/s after the fault"
ok "$(field max_speed_after_fault_mps "$j") < 2.2" || fail "gyro: $(field max_speed_after_fault_mps "$j") m/s after the fault"
echo "== 8. SecOC: a spoofer takes rimodo's place 15 s after engaging =="
{ cat "$work/rimodo.toml"; printf '\n[security]\nkey_file = "demo"\n'; } > "$work/rimodo_signed.toml"
{ cat "$work/control.toml"; printf '\n[security]\nkey_file = "demo"\nrequire = true\n'; } > "$work/control_secure.toml"
# The spoofer's frames: RIMODO_SPEED 1 m/s VALID and RIMODO_STATUS running, CRC and COUNTER right
# (rimodo encode computes them, as anyone can), every 10 ms for 5 s; no authenticator.
for k in $(seq 0 15); do
  speed[$k]=$("$rimodo" encode --dbc "$root/dbc/rimodo.dbc" RIMODO_SPEED SPEED_MPS=1 VALID=1 SOURCE=3 SPEED_STD_MPS=0.01 --counter "$k")
  status[$k]=$("$rimodo" encode --dbc "$root/dbc/rimodo.dbc" RIMODO_STATUS PAGE=0 STATE=2 --counter "$k")
done
for i in $(seq 0 499); do
  printf '(%d.%06d) vcan0 %s\n(%d.%06d) vcan0 %s\n' $((1000 + i / 100)) $(((i % 100) * 10000)) "${speed[$((i % 16))]}" \
    $((1000 + i / 100)) $(((i % 100) * 10000)) "${status[$((i % 16))]}"
done > "$work/spoof.log"
( sleep 20.5; pkill -f "rimodo run --config $work/rimodo_signed.toml"; canplayer -I "$work/spoof.log" ) &
run_config=$work/rimodo_signed.toml control_config=$work/control_secure.toml \
  drive spoof --set-speed 2 --duration 22 --fault-at 15
grep -q "control: engaged" "$work/spoof_control.log" || fail "spoof: control never engaged on rimodo's signed frames"
check_stop spoof "rimodo input stale"
echo "PASS: the loop closed on vcan by three processes; every disengagement cause handled; faulty wheel sensors caught; a spoofer refused"
