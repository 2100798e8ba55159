#!/usr/bin/env bash
# rimodo on the real drives of WID (../shared/data/wid: a Skoda Roomster with IMUs on its wheels and
# an RTK reference), end to end: `rimodo sim --from-wid` converts each trial, `rimodo replay` runs
# it with the config the conversion wrote, and what must hold on any honest run is checked: every
# output at its rate, no NaN and VALID outputs once running, the speed within a loose bound of the
# RTK speed, the same bytes from the same seed. (The accuracy figures are the benchmark's:
# tests/bench/wid_bench.sh.) Exits 77 (skipped) when the dataset is not there.
# usage: wid_test.sh RIMODO WORKDIR [WID_DIR]
set -uo pipefail
rimodo=$1
work=$2
root=$(cd "$(dirname "$0")/.." && pwd)
wid=${3:-${RIMODO_WID_DIR:-$root/../shared/data/wid}}
if [ ! -f "$wid/trial02/wheels.csv" ]; then
  echo "SKIP: no WID data at $wid (../shared/data/wid); the real-drive checks did not run"
  exit 77
fi
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }

for trial in trial02 trial04; do
  out=$work/$trial
  "$rimodo" sim --from-wid "$wid/$trial" --seed 1 -o "$out" 2> "$out.sim.err" || { cat "$out.sim.err"; fail "$trial: sim --from-wid"; }
  "$rimodo" sim --from-wid "$wid/$trial" --seed 1 -o "$out.again" 2>/dev/null || fail "$trial: sim --from-wid again"
  cmp -s "$out/input.log" "$out.again/input.log" || fail "$trial: the same seed gave other bytes"
  "$rimodo" replay --config "$out/rimodo.toml" "$out/input.log" -o "$out/out.log" 2> "$out.replay.err" ||
    { cat "$out.replay.err"; fail "$trial: replay"; }
  duration=$(awk -F, 'NR == 2 { a = $1 } END { print $1 - a }' "$out/truth.csv")
  # Rates over the trial (the first output instant to the last input): within 10 %.
  for spec in "300 100" "303 100" "301 50" "302 50" "304 50" "305 1"; do
    set -- $spec
    n=$(grep -c " can0 $1#" "$out/out.log")
    awk -v n="$n" -v d="$duration" -v hz="$2" -v id="$1" -v t="$trial" 'BEGIN {
      r = n / d; if (r < 0.9 * hz || r > 1.1 * hz) { printf "FAIL: %s: id %s at %.1f Hz, configured %d\n", t, id, r, hz; exit 1 } }' ||
      exit 1
  done
  "$rimodo" decode --dbc "$root/dbc/rimodo.dbc" "$out/out.log" > "$out/decoded.txt" 2>/dev/null || fail "$trial: decode"
  if grep -qiE '(nan|inf)( |,|\))' "$out/decoded.txt"; then
    grep -m3 -iE '(nan|inf)( |,|\))' "$out/decoded.txt"
    fail "$trial: a NaN or Inf in the output"
  fi
  # Once running (after the first 20 s), the speed is valid; the pose once the heading is aligned
  # from the motion (no compass in WID: the first 20 m of driving), so from 60 s on, but while the
  # fixes dispute it (localization.gate_dispute_fixes: about 3 s as the solution settles after the
  # alignment): at least 95 % of the time.
  awk -v t0="$(head -n 1 "$out/out.log" | cut -c2-18)" '/RIMODO_SPEED\(/ || /RIMODO_POSE\(/ {
      t = substr($1, 2, 17) + 0; pose = $0 ~ /RIMODO_POSE/; if (t - t0 < (pose ? 60 : 20)) next
      if (pose) { np++; if ($0 ~ /VALID: 0/) badp++ } else { n++; if ($0 ~ /VALID: 0/) bad++ } }
    END { if (n == 0 || bad > 0) { print "FAIL: " bad + 0 " of " n " speed outputs after 20 s not VALID"; exit 1 }
          if (np == 0 || badp > 0.05 * np) { print "FAIL: " badp + 0 " of " np " pose outputs after 60 s not VALID"; exit 1 } }' \
    "$out/decoded.txt" || fail "$trial: outputs not valid"
  "$rimodo" eval --truth "$out/truth.csv" "$out/out.log" > "$out/eval.txt" 2>&1 || { cat "$out/eval.txt"; fail "$trial: eval"; }
  speed=$(awk '/speed RMSE/ {print $3}' "$out/eval.txt")
  pose=$(awk '/position RMSE/ {print $3}' "$out/eval.txt")
  echo "$trial: ${duration} s; speed RMSE ${speed} m/s against RTK, pose RMSE ${pose} m; $(grep -o 'localizer: .*' "$out.replay.err")"
  # Loose: a wrong sign, a wrong axle or a radius off by more than 10 % fails it; accuracy is the benchmark's.
  awk -v s="$speed" 'BEGIN { exit !(s != "" && s < 0.5) }' || fail "$trial: speed RMSE ${speed} m/s against the RTK speed"
done
echo "PASS"
