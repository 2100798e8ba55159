#!/usr/bin/env bash
# rimodo's candump -L reader and writer against can-utils on vcan; run it through vcan-run:
#   tests/vcan/vcan-run bash tests/vcan/candump_compat_test.sh RIMODO [WORKDIR]
# 1. Logs rimodo wrote (tests/vcan/candump_notations.log, every notation as rimodo's writer writes
#    it, checked by can_test; and a `rimodo sim` drive) are played with canplayer while candump -L
#    records: the recorded frames equal the log's, in order (timestamps aside).
# 2. A candump -L recording of cansend traffic (two interfaces of different name lengths, so padded
#    names) is read by rimodo decode and rimodo replay with no malformed line; a malformed line
#    makes replay fail with file:line (exit 1) unless --skip-bad-lines.
# 3. log2asc converts rimodo-written logs: one ASC frame line per log frame.
# Exits non-zero on any failure, printing what differed.
set -uo pipefail

if [ $# -lt 1 ]; then
  echo "usage: $0 RIMODO [WORKDIR]" >&2
  exit 2
fi
rimodo=$(realpath "$1")
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
notations=$here/candump_notations.log

for t in candump cansend canplayer log2asc ip; do
  command -v "$t" >/dev/null || { echo "candump_compat_test: $t not found (package can-utils / iproute2)" >&2; exit 1; }
done
[ -x "$rimodo" ] || { echo "candump_compat_test: $rimodo is not executable" >&2; exit 1; }
for i in vcan0 vcan1; do
  mtu=$(cat "/sys/class/net/$i/mtu" 2>/dev/null) || { echo "candump_compat_test: $i missing" >&2; exit 1; }
  [ "$mtu" = 72 ] || { echo "candump_compat_test: $i has mtu $mtu, want 72 (CAN FD)" >&2; exit 1; }
done

own_work=0
if [ $# -ge 2 ]; then
  work=$2
  rm -rf "$work" && mkdir -p "$work"
else
  work=$(mktemp -d "${TMPDIR:-/tmp}/candump_compat.XXXXXX")
  own_work=1
fi
pids=()
long_iface=""
cleanup() {
  [ ${#pids[@]} -gt 0 ] && kill "${pids[@]}" 2>/dev/null
  wait 2>/dev/null
  [ -n "$long_iface" ] && ip link del "$long_iface" 2>/dev/null
  [ "$own_work" = 1 ] && [ "$rc" = 0 ] && rm -rf "$work"
}
rc=0
trap cleanup EXIT

fail() { echo "candump_compat_test: FAIL: $*" >&2; rc=1; }
ok() { echo "candump_compat_test: ok: $*"; }

# can-utils 2020.11's candump has no raw-DLC output (no -8 option): a frame sent with DLC 9..15
# is printed with its 8 bytes and no "_{dlc}" (its cansend/canplayer ignore the suffix too).
raw_dlc_supported=0
candump -h 2>&1 | grep -qE '^ +-8 ' && raw_dlc_supported=1

raw_receivers() {
  local n
  n=$(grep -cE ' raw$' /proc/net/can/rcvlist_all 2>/dev/null)
  echo "${n:-0}"
}

# start_candump OUT N_SOCKETS ARGS...: candump -L ARGS > OUT in the background, returning once its
# N_SOCKETS receivers are registered (one "... raw" line each in /proc/net/can/rcvlist_all).
start_candump() {
  local out=$1 n=$2
  shift 2
  local before
  before=$(raw_receivers)
  # -r: a receive buffer for the whole sim log (~14000 frames), so that candump, scheduled late on
  # a loaded machine, drops nothing (it would print "DROPCOUNT: ..." lines: -d).
  candump -L -d -r 33554432 "$@" >"$out" 2>"$out.err" &
  pids+=($!)
  candump_pid=$!
  for _ in $(seq 100); do
    [ "$(raw_receivers)" -ge $((before + n)) ] && return 0
    sleep 0.05
  done
  fail "candump $* did not register its receivers within 5 s"
  cat "$out.err" >&2
  return 1
}

# stop_candump OUT N: waits (at most 10 s) until OUT has N frame lines, then stops candump.
stop_candump() {
  local out=$1 n=$2
  for _ in $(seq 200); do
    [ "$(grep -c '^(' "$out")" -ge "$n" ] && break
    sleep 0.05
  done
  sleep 0.2  # anything beyond N would be a failure too: let it arrive
  kill "$candump_pid" 2>/dev/null
  wait "$candump_pid" 2>/dev/null
}

# The frames of a log, one "iface frame" a line, timestamps dropped.
frames() { awk '/^\(/ { print $2, $3 }' "$1"; }

# What candump records for a frame canplayer sent: FD flags with FDF (4), which Linux >= 5.14 sets on
# every FD frame it delivers, and without "_{dlc}" if candump cannot print it.
as_recorded() {
  awk -v raw_dlc="$raw_dlc_supported" '{
    f = $2
    if (match(f, /##[0-9A-F]/)) {
      d = index("0123456789ABCDEF", substr(f, RSTART + 2, 1)) - 1
      if (int(d / 4) % 2 == 0) d += 4
      f = substr(f, 1, RSTART + 1) substr("0123456789ABCDEF", d + 1, 1) substr(f, RSTART + 3)
    }
    if (!raw_dlc) sub(/_[0-9A-F]$/, "", f)
    print $1, f
  }'
}

# compare WHAT EXPECTED_FILE ACTUAL_FILE: equal, or FAIL with the first differences.
compare() {
  if cmp -s "$2" "$3"; then
    ok "$1: $(wc -l <"$3") frames equal, in order"
  else
    fail "$1: recorded frames differ from the log's (expected < > recorded):"
    diff "$2" "$3" | head -n 20 >&2
  fi
}

# --- 1. rimodo-written logs played by canplayer, recorded by candump -L -------------------------
"$rimodo" sim -s husky-straight -o "$work/sim" --iface vcan0 >"$work/sim.out" 2>&1 ||
  { fail "rimodo sim failed:"; cat "$work/sim.out" >&2; }
[ "$raw_dlc_supported" = 1 ] || echo "candump_compat_test: note: this candump prints no raw DLC (_{dlc}); it is compared without"

play_and_record() {  # NAME LOG [canplayer options]
  local name=$1 log=$2
  shift 2
  local n
  n=$(grep -c '^(' "$log")
  # The error mask filter (#FFFFFFFF) makes candump record error frames too.
  start_candump "$work/$name.rec" 1 vcan0,0:0,#FFFFFFFF || return
  canplayer -I "$log" "$@" 2>"$work/$name.player.err" || { fail "$name: canplayer failed:"; cat "$work/$name.player.err" >&2; }
  stop_candump "$work/$name.rec" "$n"
  if grep -v '^(' "$work/$name.rec" | grep -q .; then
    fail "$name: candump printed lines that are not frames (DROPCOUNT: its receive buffer overflowed):"
    grep -v '^(' "$work/$name.rec" | head -n 5 >&2
  fi
  frames "$log" | as_recorded >"$work/$name.expected"
  frames "$work/$name.rec" >"$work/$name.recorded"
  compare "$name played by canplayer" "$work/$name.expected" "$work/$name.recorded"
}
play_and_record notations "$notations"
[ -f "$work/sim/input.log" ] && play_and_record sim "$work/sim/input.log"

# --- 2. a candump -L recording of cansend traffic, read by rimodo --------------------------------
# Two interfaces of different name lengths make candump pad the shorter name: "(t)     vcan0 ...".
if ip link add dev vcanlong0 type vcan 2>/dev/null && ip link set vcanlong0 mtu 72 up; then
  long_iface=vcanlong0
  other=vcanlong0
else
  echo "candump_compat_test: note: cannot add vcanlong0 (not root?); recording vcan0 and vcan1, no padding"
  other=vcan1
fi
sends=(
  vcan0 123#DEADBEEF             # classic
  vcan0 5A1#11.2233.44556677.88  # with separators (candump prints none)
  vcan0 000#                     # no data
  vcan0 12345678#00112233        # extended
  vcan0 123#R                    # remote
  vcan0 00000123#R3              # remote with a length, extended
  vcan0 124##0                   # CAN FD, each flags nibble the kernel keeps
  vcan0 124##1AABB
  vcan0 124##2AABB
  vcan0 124##30011223344556677
  vcan0 12345678##F00112233445566778899AABBCCDDEEFF
  vcan0 124##100112233445566778899AABBCC  # 13 bytes: the kernel pads to 16
  vcan0 20000004#0000080000000000  # error frame (CAN_ERR_CRTL)
  vcan0 321#1122334455667788_C   # raw DLC C, if cansend knows it
  "$other" 7FF#0102
  "$other" 1FFFFFFF##5
)
n_sends=$((${#sends[@]} / 2))
if start_candump "$work/cansend.log" 2 vcan0,0:0,#FFFFFFFF "$other"; then
  for ((i = 0; i < ${#sends[@]}; i += 2)); do
    cansend "${sends[i]}" "${sends[i + 1]}" || fail "cansend ${sends[i]} ${sends[i + 1]} failed"
  done
  stop_candump "$work/cansend.log" "$n_sends"
  grep -v '^(' "$work/cansend.log" | grep -q . && fail "candump printed lines that are not frames"
  got=$(grep -c '^(' "$work/cansend.log")
  [ "$got" = "$n_sends" ] || fail "candump recorded $got frames of the $n_sends sent"
  echo "candump_compat_test: candump -L recorded:"
  sed 's/^/    /' "$work/cansend.log"
  if [ -n "$long_iface" ] && ! grep -qE '^\([0-9]+\.[0-9]{6}\) {5}vcan0 ' "$work/cansend.log"; then
    fail "candump did not pad vcan0 to the width of $long_iface (the case this checks)"
  fi

  # rimodo decode reads every line as a frame, with the interface names unpadded.
  "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" --json "$work/cansend.log" >"$work/decode.json" 2>"$work/decode.err"
  drc=$?
  summary=$(tail -n 1 "$work/decode.err")
  if [ $drc != 0 ] || ! grep -q "rimodo decode: $n_sends frames, .* 0 bad lines" <<<"$summary"; then
    fail "rimodo decode of the candump log (exit $drc): want $n_sends frames, 0 bad lines:"
    cat "$work/decode.err" >&2
  else
    ok "$summary"
  fi
  n0=$(grep -c '"iface":"vcan0"' "$work/decode.json")
  n1=$(grep -c "\"iface\":\"$other\"" "$work/decode.json")
  [ "$n0" = $((n_sends - 2)) ] && [ "$n1" = 2 ] ||
    fail "rimodo decode saw $n0 frames on vcan0 (want $((n_sends - 2))) and $n1 on $other (want 2)"

  # rimodo replay reads it with CandumpReader, which stops at a malformed line.
  sed "s/^interfaces = .*/interfaces = [\"vcan0\", \"$other\"]/" "$root/deploy/rimodo.toml" >"$work/rimodo.toml"
  grep -q "^interfaces = \[\"vcan0\"" "$work/rimodo.toml" || fail "could not set can.interfaces in $work/rimodo.toml"
  if "$rimodo" replay -c "$work/rimodo.toml" "$work/cansend.log" -o "$work/replay.out" 2>"$work/replay.err"; then
    if grep -qiE 'malformed|error' "$work/replay.err"; then
      fail "rimodo replay of the candump log complained:"
      cat "$work/replay.err" >&2
    else
      ok "rimodo replay read the candump log: $(grep -o '[0-9]* frames in' "$work/replay.err")"
    fi
    grep -q "$n_sends frames in" "$work/replay.err" || { fail "rimodo replay did not read $n_sends frames:"; cat "$work/replay.err" >&2; }
  else
    fail "rimodo replay of the candump log failed:"
    cat "$work/replay.err" >&2
  fi

  # A DROPCOUNT line (as candump -d prints) is skipped; a malformed frame line is an error.
  { head -n 3 "$work/cansend.log"
    echo "DROPCOUNT: dropped 2 CAN frames on 'vcan0' socket (total drops 2)"
    echo "(1700000000.000000) vcan0 1234#00"
    tail -n +4 "$work/cansend.log"; } >"$work/bad.log"
  "$rimodo" replay -c "$work/rimodo.toml" "$work/bad.log" -o "$work/bad.out" 2>"$work/bad.err"
  brc=$?
  if [ $brc = 4 ] && grep -q "bad.log:5: id '1234'" "$work/bad.err"; then
    ok "rimodo replay of a malformed log: exit 4 (input data), $(grep -o 'bad.log:5:[^(]*' "$work/bad.err")"
  else
    fail "rimodo replay of a malformed log: exit $brc (want 4), want 'bad.log:5: id ...':"
    cat "$work/bad.err" >&2
  fi
  if "$rimodo" replay -c "$work/rimodo.toml" --skip-bad-lines "$work/bad.log" -o "$work/bad.out" 2>"$work/skip.err" &&
      grep -q "1 malformed log lines skipped" "$work/skip.err" && grep -q "$n_sends frames in" "$work/skip.err"; then
    ok "rimodo replay --skip-bad-lines skipped the malformed line and read the $n_sends frames"
  else
    fail "rimodo replay --skip-bad-lines:"
    cat "$work/skip.err" >&2
  fi
fi

# --- 3. log2asc reads rimodo-written logs --------------------------------------------------------
# log2asc 2020.11: log2asc [-I infile] [-O outfile] can-interfaces...; one line per frame, each
# starting with its time in seconds ("   0.000100 1  123  Rx   d 4 DE AD BE EF", CANFD and
# ErrorFrame lines alike), after a three-line header.
for log in "$notations" "$work/sim/input.log"; do
  [ -f "$log" ] || continue
  name=$(basename "$log" .log)
  if ! log2asc -I "$log" -O "$work/$name.asc" vcan0 2>"$work/$name.asc.err"; then
    fail "log2asc -I $log failed:"
    cat "$work/$name.asc.err" >&2
    continue
  fi
  want=$(grep -c '^(' "$log")
  got=$(grep -cE '^ *[0-9]+\.[0-9]+ ' "$work/$name.asc")
  if [ "$got" = "$want" ]; then
    ok "log2asc $name.log: $got frame lines"
  else
    fail "log2asc $name.log: $got frame lines, want $want:"
    head -n 20 "$work/$name.asc" >&2
  fi
done

[ $rc = 0 ] && echo "candump_compat_test: PASS" || echo "candump_compat_test: FAILED (work dir $work)" >&2
exit $rc
