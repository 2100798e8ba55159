#!/usr/bin/env bash
# SecOC end to end on a log: the simulator signs the wheel gateway's frames (demo key); rimodo with
# [security] require = true takes the same drive to the same accuracy, signs its own outputs, and
# drops the frames an attacker changed (GYRO_Z doubled, CRC and COUNTER made right) instead of
# believing them.   usage: secoc_replay_test.sh RIMODO ROOT WORK
set -euo pipefail
rimodo=$1 root=$2 work=$3
rm -rf "$work" && mkdir -p "$work"
failures=0
fail() { echo "FAIL: $*"; failures=$((failures+1)); }
"$rimodo" sim --scenario husky-loop --seed 2 -o "$work/sim" >/dev/null 2>&1
sed -e 's/^key_file = ""/key_file = "demo"/' -e 's/^require = false/require = true/' "$root/deploy/rimodo.toml" > "$work/secure.toml"
grep -q '^require = true' "$work/secure.toml" || { echo "FAIL: could not make the secure config"; exit 1; }

auth_in=$(grep -c ' 11F#' "$work/sim/input.log" || true)
gyro_in=$(grep -c ' 110#' "$work/sim/input.log" || true)
echo "sim: $gyro_in WHEEL_GYRO_L frames, $auth_in WHEEL_GATEWAY_AUTH frames"
[ "$auth_in" -ge $((4 * gyro_in)) ] || fail "the simulator did not sign each wheel frame"

"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/sim/input.log" -o "$work/plain.log" 2>/dev/null
"$rimodo" replay --config "$work/secure.toml" "$work/sim/input.log" -o "$work/secure.log" 2> "$work/secure.err"
plain=$("$rimodo" eval --truth "$work/sim/truth.csv" "$work/plain.log" | awk '/speed RMSE/ {print $3}')
secure=$("$rimodo" eval --truth "$work/sim/truth.csv" "$work/secure.log" | awk '/speed RMSE/ {print $3}')
echo "speed RMSE: $plain m/s without SecOC, $secure m/s with it required"
[ "$plain" = "$secure" ] || fail "requiring SecOC changed a clean drive's speed RMSE ($plain -> $secure)"
grep -q "in (required): 0 frames dropped unauthenticated, 0 authenticators that fit no frame, 0 replayed" "$work/secure.err" ||
  { grep SecOC "$work/secure.err"; fail "a clean signed drive lost frames to SecOC"; }
auth_out=$(grep -c ' 31F#' "$work/secure.log" || true)
speed_out=$(grep -c ' 300#' "$work/secure.log" || true)
[ "$auth_out" -gt "$speed_out" ] || fail "rimodo did not sign its outputs ($auth_out RIMODO_AUTH for $speed_out RIMODO_SPEED)"
# The same output but for the authenticators: signing changes nothing else.
cmp <(grep -v ' 31F#' "$work/secure.log") "$work/plain.log" || fail "signing changed rimodo's other outputs"

# The attacker rewrites both wheels' GYRO_Z (doubled) for 20 s, with CRC and COUNTER right.
"$rimodo" inject -f "wheel-slip:wheels@60:20=2" "$work/sim/input.log" -o "$work/forged.log" 2>/dev/null
"$rimodo" replay --config "$work/secure.toml" "$work/forged.log" -o "$work/forged_out.log" 2> "$work/forged.err"
dropped=$(sed -n 's/.*in (required): \([0-9]*\) frames dropped unauthenticated.*/\1/p' "$work/forged.err")
echo "forged for 20 s: $dropped frames dropped unauthenticated"
[ -n "$dropped" ] && [ "$dropped" -ge 3800 ] || fail "the forged frames were not dropped ($dropped)"
forged_rmse=$("$rimodo" eval --truth "$work/sim/truth.csv" "$work/forged_out.log" | awk '/speed RMSE/ {print $3}')
echo "speed RMSE with the forged frames dropped: $forged_rmse m/s"
awk -v r="$forged_rmse" 'BEGIN { exit !(r < 0.05) }' || fail "speed RMSE $forged_rmse m/s with the forgery dropped"

if [ "$failures" != 0 ]; then echo "secoc_replay_test: $failures FAILED"; exit 1; fi
echo "secoc_replay_test: PASS"
