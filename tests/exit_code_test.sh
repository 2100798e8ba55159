#!/usr/bin/env bash
# Every subcommand exits with the code of its error's kind (README "Exit codes", common/exit_code.h):
# 0 success, 1 runtime, 2 usage, 3 config, 4 input data. Each case runs the real binaries and fails
# before any real work, so the whole test takes about a second.
# usage: exit_code_test.sh RIMODO RIMODOD WORKDIR
set -uo pipefail
rimodo=$1
rimodod=$2
work=$3
root=$(cd "$(dirname "$0")/.." && pwd)
rm -rf "$work" && mkdir -p "$work"

failures=0
# expect CODE WHAT COMMAND...: COMMAND exits with CODE (its stderr kept in $work/last.err).
expect() {
  local want=$1 what=$2
  shift 2
  local rc=0
  "$@" > "$work/last.out" 2> "$work/last.err" < /dev/null || rc=$?
  if [ "$rc" = "$want" ]; then
    echo "ok   $rc  $what"
  else
    echo "FAIL $what: exit $rc, want $want: $*"
    sed 's/^/       /' "$work/last.err" | head -n 5
    failures=$((failures + 1))
  fi
}

good_log=$work/good.log
printf '(1700000000.000000) can0 123#01\n(1700000000.010000) can0 123#02\n' > "$good_log"
bad_log=$work/bad.log
printf '(1700000000.000000) can0 123#01\n(garbage) can0 12#\n' > "$bad_log"
printf '[vehicle]\nno_such_key = 1\n' > "$work/bad_key.toml"
printf '[vehicle]\ntrack_m = -1\n' > "$work/bad_value.toml"
printf '[dbc]\nrimodo = "%s"\n' "$work/not_a.dbc" > "$work/bad_dbc.toml"
printf '[dbc]\nrimodo = "%s"\n' "$work/missing.dbc" > "$work/missing_dbc.toml"
printf 'VERSION "x"\nBO_ oops\n' > "$work/not_a.dbc"
printf '1,0,0,0,0\n2,1,0,0,1\n' > "$work/bad_truth.csv"
printf 't_s,x_m,y_m,yaw_rad,speed_mps\n1,0,0,0,0\n2,1,0,0,1\n' > "$work/truth.csv"
printf 'BO_ 1 M: 1 X\n SG_ S : 8|8@1+ (1,0) [0|0] "" X\n' > "$work/warning.dbc"
cfg=$root/deploy/rimodo.toml

# 0: help and version are not errors.
expect 0 "rimodo --help" "$rimodo" --help
expect 0 "rimodo --version" "$rimodo" --version
expect 0 "rimodo replay --help" "$rimodo" replay --help
expect 0 "rimodod --help" "$rimodod" --help
expect 0 "monitor --once: the screen as text" "$rimodo" monitor --once --log "$good_log"
expect 0 "monitor --once: a bad line is counted and shown, not fatal" "$rimodo" monitor --once --log "$bad_log"
grep -q "bad lines 1" "$work/last.out" || { echo "FAIL monitor does not show the bad line"; failures=$((failures + 1)); }

# 2, usage: every command-line error, CLI11's or the subcommand's own.
expect 2 "rimodo without a subcommand" "$rimodo"
expect 2 "an unknown flag" "$rimodo" replay --no-such-flag --config "$cfg" "$good_log" -o "$work/o.log"
expect 2 "a missing required option" "$rimodo" replay "$good_log"
expect 2 "a config file that does not exist" "$rimodo" replay --config "$work/missing.toml" "$good_log" -o "$work/o.log"
expect 2 "an unknown subcommand" "$rimodo" frobnicate
expect 2 "rimodod: an unknown flag" "$rimodod" run --no-such-flag
expect 2 "rimodod: run without --config" "$rimodod" run
expect 2 "sim: an unknown scenario" "$rimodo" sim --scenario no-such-scenario -o "$work/sim"
expect 2 "sim: no -o DIR" "$rimodo" sim --scenario husky-short
expect 2 "sim: a gyro rate out of range" "$rimodo" sim --gyro-rate-hz 5 -o "$work/sim"
expect 2 "sim --closed-loop: a bad --inject" "$rimodo" sim --closed-loop --inject slip@3 -o "$work/cl"
expect 2 "inject: a bad --fault" "$rimodo" inject --fault gyro-zap@1 "$good_log" -o "$work/o.log"
expect 2 "sim: a bad --fault" "$rimodo" sim --fault gyro-zero@1:0 -o "$work/sim"
expect 2 "plot: a --track without a label" "$rimodo" plot --track "$good_log" -o "$work/p.svg"
expect 2 "plot: a --signal the DBC lacks" "$rimodo" plot --signal RIMODO_STATUS.NO_SUCH_SIGNAL --log "$good_log" -o "$work/p.svg"
grep -q "RIMODO_STATUS has no signal NO_SUCH_SIGNAL; it has: " "$work/last.err" || { echo "FAIL the error does not name the signal and list those there are"; failures=$((failures + 1)); }
expect 2 "monitor: no input" "$rimodo" monitor --once
expect 2 "monitor: no terminal for the live view" "$rimodo" monitor --log "$good_log"
expect 2 "monitor: a key file that does not exist" "$rimodo" monitor --once --key "$work/missing.key" --log "$good_log"
expect 2 "encode: a message the DBC lacks" "$rimodo" encode --dbc "$root/dbc/rimodo.dbc" NO_SUCH_MESSAGE

# 3, config: the config file or a DBC it names is invalid.
expect 3 "replay: a config with an unknown key" "$rimodo" replay --config "$work/bad_key.toml" "$good_log" -o "$work/o.log"
grep -q "no_such_key" "$work/last.err" || { echo "FAIL the error does not name the key"; failures=$((failures + 1)); }
expect 3 "replay: a config with a bad value" "$rimodo" replay --config "$work/bad_value.toml" "$good_log" -o "$work/o.log"
expect 3 "replay: a config naming a DBC that lacks a message" "$rimodo" replay --config "$work/bad_dbc.toml" "$good_log" -o "$work/o.log"
expect 3 "replay: a config naming a missing DBC" "$rimodo" replay --config "$work/missing_dbc.toml" "$good_log" -o "$work/o.log"
expect 3 "eval: a config with an unknown key" "$rimodo" eval --config "$work/bad_key.toml" --truth "$work/bad_truth.csv" "$good_log"
expect 3 "inject: a config with an unknown key" "$rimodo" inject --config "$work/bad_key.toml" -f gyro-zero@0 "$good_log" -o "$work/o.log"
expect 3 "sim --closed-loop: a config with an unknown key" "$rimodo" sim --closed-loop --config "$work/bad_key.toml" -o "$work/cl"
expect 3 "rimodod run: a config with an unknown key" "$rimodod" run --config "$work/bad_key.toml"
expect 3 "rimodo run: a config naming a DBC that lacks a message" "$rimodo" run --config "$work/bad_dbc.toml"
expect 3 "monitor: a config with an unknown key" "$rimodo" monitor --once --config "$work/bad_key.toml" --log "$good_log"
expect 3 "rimodod control: a config with an unknown key" "$rimodod" control --config "$work/bad_key.toml"
# The start-up check: the husky's wheels (wheels.*.axle_sign) with their frames swapped, replayed
# with --strict, is a config error that names the cause; without --strict the replay completes.
"$rimodo" sim --scenario husky-short --seed 3 -o "$work/swapsim" > /dev/null 2>&1
"$rimodo" inject --fault swap-wheels@0:1000 "$work/swapsim/input.log" -o "$work/swapped.log" > /dev/null 2>&1
expect 3 "replay --strict: wheel frames swapped from the start" "$rimodo" replay --strict --config "$cfg" "$work/swapped.log" -o "$work/o.log"
grep -q "left/right wheel frames swapped" "$work/last.err" || { echo "FAIL: replay --strict does not name the swapped wheels"; cat "$work/last.err"; exit 1; }
expect 0 "replay: wheel frames swapped, not strict" "$rimodo" replay --config "$cfg" "$work/swapped.log" -o "$work/o.log"

# 4, input data: a malformed log, truth.csv or DBC given as input.
expect 4 "replay: a malformed log line" "$rimodo" replay --config "$cfg" "$bad_log" -o "$work/o.log"
grep -q "bad.log:2:" "$work/last.err" || { echo "FAIL the error does not name bad.log:2"; failures=$((failures + 1)); }
expect 4 "inject: a malformed log line" "$rimodo" inject -f gyro-zero@0 "$bad_log" -o "$work/o.log"
expect 4 "eval: a malformed truth.csv" "$rimodo" eval --truth "$work/bad_truth.csv" "$good_log"
expect 4 "plot: a malformed log line" "$rimodo" plot --track "x=$bad_log" -o "$work/p.svg"
expect 4 "dbc check --strict: warnings" "$rimodo" dbc check --strict "$work/warning.dbc"
head -c 50000 /dev/urandom > "$work/garbage.bin"
expect 4 "decode: a random file (not a candump log)" "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" "$work/garbage.bin"
expect 4 "decode: a malformed log line" "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" "$bad_log"
expect 4 "monitor: a --dbc that does not load" "$rimodo" monitor --once --dbc "$work/not_a.dbc" --log "$good_log"
expect 4 "dbc check: a random file (not a DBC)" "$rimodo" dbc check "$work/garbage.bin"

# 1, runtime: the run itself failed (here: an output that cannot be written, a CAN interface that
# cannot be opened: this kernel's or a container's, either way no such interface).
printf '[can]\ninterfaces = ["rimodo-none0"]\noutput_interface = "rimodo-none0"\n' > "$work/no_iface.toml"
expect 1 "rimodod run: a CAN interface that cannot be opened" "$rimodod" run --config "$work/no_iface.toml"
expect 1 "monitor: a CAN interface that cannot be opened" "$rimodo" monitor --iface rimodo-none0 --snapshot-after 0
expect 1 "replay: an unwritable output" "$rimodo" replay --config "$cfg" "$good_log" -o "$work/no/such/dir/o.log"
expect 1 "inject: an unwritable output" "$rimodo" inject -f gyro-zero@0 "$good_log" -o "$work/no/such/dir/o.log"
expect 1 "plot: an unwritable output" "$rimodo" plot --truth "$work/truth.csv" -o "$work/no/such/dir/p.svg"
expect 1 "decode: a log that cannot be opened" "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" "$work/missing.log"

if [ "$failures" != 0 ]; then
  echo "exit_code_test: $failures FAILED"
  exit 1
fi
echo "exit_code_test: PASS"
