#!/usr/bin/env bash
# rimodo monitor on a live bus; run it through vcan-run (tests/CMakeLists.txt: vcan_live_view_shows_the_bus_as_played).
# canplayer plays a simulated drive onto vcan0 at its real pace while `rimodo monitor --iface vcan0
# --snapshot-after 4` listens: the text screen shows the wheel gyros near their 200 Hz with E2E,
# input health and SecOC (demo key) ok, stamped by the kernel. Exits non-zero on failure.
# usage: monitor_vcan_test.sh RIMODO WORKDIR
set -uo pipefail
rimodo=$1
work=$2
rm -rf "$work" && mkdir -p "$work"
fail() { echo "monitor_vcan_test: FAIL: $*" >&2; exit 1; }
command -v canplayer >/dev/null || fail "canplayer not found (package can-utils)"

"$rimodo" sim --scenario husky-short --iface vcan0 -o "$work/sim" >"$work/sim.out" 2>&1 || { cat "$work/sim.out" >&2; fail "rimodo sim"; }
canplayer -I "$work/sim/input.log" 2>"$work/player.err" &
player=$!
trap 'kill "$player" 2>/dev/null; wait 2>/dev/null' EXIT
sleep 0.5  # the monitor starts listening after the first frames: its rates are of a running bus
rc=0
"$rimodo" monitor --iface vcan0 --key demo --snapshot-after 4 >"$work/screen.txt" 2>"$work/monitor.err" || rc=$?
[ "$rc" = 0 ] || { cat "$work/monitor.err" >&2; fail "rimodo monitor exited $rc"; }
cat "$work/screen.txt"
# ID NAME RATE/Hz COUNT AGE/s E2E HEALTH AUTH BADCRC ...
row=$(awk '$2 == "WHEEL_GYRO_L"' "$work/screen.txt")
[ -n "$row" ] || fail "no WHEEL_GYRO_L row"
read -r _ _ rate count age e2e health auth bad_crc _ <<<"$row"
awk -v r="$rate" 'BEGIN { exit !(r > 180 && r < 220) }' || fail "WHEEL_GYRO_L at $rate Hz, want about 200"
[ "$e2e" = ok ] && [ "$health" = ok ] && [ "$auth" = ok ] && [ "$bad_crc" = 0 ] ||
  fail "WHEEL_GYRO_L: E2E $e2e, health $health, SecOC $auth, $bad_crc bad CRCs; want ok ok ok 0"
awk -v a="$age" 'BEGIN { exit !(a < 0.1) }' || fail "WHEEL_GYRO_L's newest frame $age s old on a live bus"
grep -q '^frames [1-9]' "$work/screen.txt" || fail "no frames counted"
echo "monitor_vcan_test: PASS ($count WHEEL_GYRO_L frames at $rate Hz)"
