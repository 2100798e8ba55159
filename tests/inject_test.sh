#!/usr/bin/env bash
# rimodo inject and rimodo sim --fault on a short simulated drive, then rimodo replay of the faulty log:
# the faults reach the log re-signed (the replay drops none of them for a bad CRC), the same seed gives
# the same bytes, sim --fault writes what inject writes, and the command line's mistakes are usage errors.
# usage: inject_test.sh RIMODO WORKDIR
set -euo pipefail
rimodo=$1
work=$2
root=$(cd "$(dirname "$0")/.." && pwd)
config=$root/deploy/rimodo.toml
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }

"$rimodo" sim --scenario husky-straight --seed 3 -o "$work/sim" 2>/dev/null
"$rimodo" inject --fault gyro-zero:left@5:3 --fault swap-wheels@9 --seed 3 --config "$config" \
  "$work/sim/input.log" -o "$work/faulty.log" 2> "$work/inject.err"
grep -q "gyro-zero:left@5:3: [1-9][0-9]* frames changed" "$work/inject.err" || { cat "$work/inject.err"; fail "no summary of gyro-zero"; }
[ "$(wc -l < "$work/faulty.log")" = "$(wc -l < "$work/sim/input.log")" ] || fail "inject changed the number of frames"
cmp -s "$work/sim/input.log" "$work/faulty.log" && fail "inject left the log as it was"

# The same seed, the same bytes; sim --fault injects the same way into the log it writes.
"$rimodo" inject -f gyro-zero:left@5:3 -f swap-wheels@9 --seed 3 "$work/sim/input.log" -o "$work/again.log" 2>/dev/null
cmp "$work/faulty.log" "$work/again.log" || fail "two injections with one seed differ"
"$rimodo" sim --scenario husky-straight --seed 3 -o "$work/simf" --fault gyro-zero:left@5:3 --fault swap-wheels@9 2>/dev/null
cmp "$work/faulty.log" "$work/simf/input.log" || fail "sim --fault wrote another log than inject"
cmp "$work/sim/truth.csv" "$work/simf/truth.csv" || fail "sim --fault changed truth.csv"

# The faulty frames carry a correct CRC and COUNTER: the replay drops none and sees no counter jump.
"$rimodo" replay --config "$config" "$work/faulty.log" -o "$work/out.log" 2> "$work/replay.err"
grep -q "dropped: 0 bad CRC" "$work/replay.err" || { cat "$work/replay.err"; fail "re-signed frames were dropped"; }
grep -q " 0 counter jumps" "$work/replay.err" || { cat "$work/replay.err"; fail "the COUNTER sequence was broken"; }
"$rimodo" replay --config "$config" "$work/sim/input.log" -o "$work/clean.log" 2>/dev/null
cmp -s "$work/clean.log" "$work/out.log" && fail "the faults did not change what rimodo published"
# A transport fault is seen as one: every speedometer frame of a second with a corrupt CRC.
"$rimodo" inject -f bad-crc:speedo@4:1 "$work/sim/input.log" -o "$work/crc.log" 2>/dev/null
"$rimodo" replay --config "$config" "$work/crc.log" -o "$work/crc_out.log" 2> "$work/crc.err"
grep -q "dropped: 50 bad CRC" "$work/crc.err" || { cat "$work/crc.err"; fail "bad-crc did not corrupt 50 speedometer frames"; }

# Mistakes: a bad fault (naming it), -o the input, a fault after the log's end: usage (2).
expect_usage() {
  local what=$1 pattern=$2
  shift 2
  local rc=0
  "$@" 2> "$work/err" || rc=$?
  [ "$rc" = 2 ] || { cat "$work/err"; fail "$what exited $rc, want 2"; }
  grep -q -- "$pattern" "$work/err" || { cat "$work/err"; fail "$what: the error does not say '$pattern'"; }
}
expect_usage "an unknown kind" "--fault gyro-zap@1: unknown fault kind" \
  "$rimodo" inject -f gyro-zap@1 "$work/sim/input.log" -o "$work/x.log"
expect_usage "-o the input" "is the input log" \
  "$rimodo" inject -f gyro-zero@1 "$work/sim/input.log" -o "$work/sim/../sim/input.log"
expect_usage "a fault after the end" "starts after the log's end" \
  "$rimodo" inject -f gyro-zero@500 "$work/sim/input.log" -o "$work/x.log"
expect_usage "sim --fault with a bad duration" "DURATION '0'" \
  "$rimodo" sim --scenario husky-straight -o "$work/bad" --fault silence@1:0
echo "PASS: inject, sim --fault and replay of the faulty log"
