#!/usr/bin/env bash
# rimodo replay is bit-for-bit repeatable, and its output of a simulated drive is accurate.
# usage: replay_test.sh RIMODO WORKDIR
set -euo pipefail
rimodo=$1
work=$2
root=$(cd "$(dirname "$0")/.." && pwd)
rm -rf "$work" && mkdir -p "$work"

"$rimodo" sim --scenario husky-loop --seed 7 -o "$work/sim"
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/sim/input.log" -o "$work/out1.log"
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/sim/input.log" -o "$work/out2.log"
cmp "$work/out1.log" "$work/out2.log" || { echo "FAIL: two replays of the same log differ"; exit 1; }
echo "two replays identical: $(wc -l < "$work/out1.log") frames, sha256 $(sha256sum < "$work/out1.log" | cut -c1-16)"

"$rimodo" eval --truth "$work/sim/truth.csv" "$work/out1.log" | tee "$work/eval.txt"
speed_rmse=$(awk '/^  speed RMSE/ {print $3}' "$work/eval.txt")
[ "$(grep -c '^  speed RMSE' "$work/eval.txt")" = 1 ] || { echo "FAIL: eval printed more than one 'speed RMSE' line"; exit 1; }
final_err=$(awk '/final position error/ {print $4}' "$work/eval.txt")
# The skeleton's bounds: bias-removed gyro speed is within centimetres per second of the truth;
# dead reckoning closes a 250 m loop within 2 % of the distance (the paper reports about 1.5 %).
awk -v s="$speed_rmse" -v e="$final_err" 'BEGIN {
  if (s == "" || e == "") { print "FAIL: eval printed no figures"; exit 1 }
  if (s > 0.03) { print "FAIL: speed RMSE " s " m/s > 0.03"; exit 1 }
  if (e > 5.0)  { print "FAIL: final position error " e " m > 5 m"; exit 1 }
  print "PASS: speed RMSE " s " m/s, final position error " e " m"
}'

# A bad config is refused with the key named (exit 3, config); a corrupt log line fails the replay
# (exit 4, input data) with file:line, unless --skip-bad-lines, which skips it.
printf '[vehicle]\ntrack_m = -1\n' > "$work/bad.toml"
rc=0
"$rimodo" replay --config "$work/bad.toml" "$work/sim/input.log" -o "$work/x.log" 2> "$work/bad.err" || rc=$?
[ "$rc" = 3 ] || { echo "FAIL: replay with a negative track exited $rc, want 3"; cat "$work/bad.err"; exit 1; }
grep -q "vehicle.track_m" "$work/bad.err" || { echo "FAIL: error does not name vehicle.track_m:"; cat "$work/bad.err"; exit 1; }
{ head -n 1000 "$work/sim/input.log"; echo "(garbage) can0 12#"; tail -n +1001 "$work/sim/input.log"; } > "$work/corrupt.log"
rc=0
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/corrupt.log" -o "$work/out3.log" 2> "$work/corrupt.err" || rc=$?
[ "$rc" = 4 ] || { echo "FAIL: replay of a corrupt log exited $rc, want 4"; cat "$work/corrupt.err"; exit 1; }
grep -q "corrupt.log:1001" "$work/corrupt.err" || { echo "FAIL: the bad line was not reported with file:line"; cat "$work/corrupt.err"; exit 1; }
# ... and leaves no output that looks complete (issue 18: it left the first 1000 lines' output).
[ ! -e "$work/out3.log" ] && [ ! -e "$work/out3.log.partial" ] || { echo "FAIL: a failed replay left an output"; ls -la "$work"; exit 1; }
"$rimodo" replay --config "$root/deploy/rimodo.toml" --skip-bad-lines "$work/corrupt.log" -o "$work/out3.log" 2> "$work/corrupt.err"
grep -q "1 malformed log lines skipped (last: .*corrupt.log:1001" "$work/corrupt.err" ||
  { echo "FAIL: --skip-bad-lines did not report the skipped line"; cat "$work/corrupt.err"; exit 1; }
cmp "$work/out1.log" "$work/out3.log" || { echo "FAIL: skipping the bad line changed the output"; exit 1; }
echo "PASS: bad config and bad log line reported"

# The output named as the input is refused (exit 2, usage), and the log is kept whole (it was
# truncated to 0 bytes).
cp "$work/sim/input.log" "$work/same.log"
rc=0
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/same.log" -o "$work/same.log" 2> "$work/same.err" || rc=$?
[ "$rc" = 2 ] || { echo "FAIL: replay X -o X exited $rc, want 2"; cat "$work/same.err"; exit 1; }
cmp "$work/sim/input.log" "$work/same.log" || { echo "FAIL: replay X -o X changed X"; exit 1; }
# A log cut in the middle of its last line: that line is not a frame (its payload may be cut short
# and still parse), and the replay says so.
{ cat "$work/sim/input.log"; printf '(1700000999.000000) can0 110#0102'; } > "$work/cut.log"
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$work/cut.log" -o "$work/cut_out.log" 2> "$work/cut.err"
grep -q "the last line has no newline" "$work/cut.err" || { echo "FAIL: the cut last line was not reported"; cat "$work/cut.err"; exit 1; }
cmp "$work/out1.log" "$work/cut_out.log" || { echo "FAIL: the cut last line changed the output"; exit 1; }
echo "PASS: replay X -o X refused, X kept; a cut last line reported, not read"

# Issue 19: the summary as JSON, the track for evo (TUM) and as CSV, progress on stderr, a
# compressed input, and many logs in one call (each output as its single replay's, byte for byte).
cfg=$root/deploy/rimodo.toml
"$rimodo" replay --config "$cfg" "$work/sim/input.log" -o "$work/s.log" --summary-json "$work/s.json" \
  --track "$work/s.tum" --progress always 2> "$work/s.err"
cmp "$work/out1.log" "$work/s.log" || { echo "FAIL: --summary-json/--track changed the output"; exit 1; }
grep -q '% of the log' "$work/s.err" || { echo "FAIL: --progress always printed no progress"; cat "$work/s.err"; exit 1; }
for key in '"version"' '"frames"' '"calibration"' '"time_share"' '"RIMODO_STATUS.STATE"' '"running"' '"gyro_bias_z_radps"' '"scale_std"'; do
  grep -q "$key" "$work/s.json" || { echo "FAIL: the summary has no $key"; cat "$work/s.json"; exit 1; }
done
frames_out=$(wc -l < "$work/s.log")
grep -q "\"out\": $frames_out" "$work/s.json" || { echo "FAIL: the summary's frames out is not the log's $frames_out"; exit 1; }
poses=$("$rimodo" decode --dbc "$root/dbc/rimodo.dbc" --json "$work/s.log" 2>/dev/null | grep -c '"name":"RIMODO_POSE".*"VALID":1')
rows=$(wc -l < "$work/s.tum")
[ "$rows" = "$poses" ] || { echo "FAIL: the TUM track has $rows rows, the log $poses valid RIMODO_POSE"; exit 1; }
awk 'NF != 8 { bad = 1 } END { exit bad }' "$work/s.tum" || { echo "FAIL: a TUM line without 8 fields"; exit 1; }
"$rimodo" replay --config "$cfg" "$work/sim/input.log" -o "$work/o.log" --track "$work/o.csv" --track-frame odom 2>/dev/null
head -n 1 "$work/o.csv" | grep -qx 't_s,x_m,y_m,yaw_rad' || { echo "FAIL: the CSV track has no header"; exit 1; }
[ "$(sed -n 2p "$work/o.csv" | cut -d, -f2)" = "0.0000" ] || { echo "FAIL: the odom track does not start at 0"; head -3 "$work/o.csv"; exit 1; }
echo "PASS: summary JSON ($frames_out frames out), TUM track ($rows poses), odom CSV, progress"

gzip -c "$work/sim/input.log" > "$work/in_b.log.gz"
cp "$work/sim/input.log" "$work/in_a.log"
"$rimodo" replay --config "$cfg" "$work/in_a.log" "$work/in_b.log.gz" -o "$work/many" --jobs 2 --summary-json yes 2> "$work/many.err" ||
  { cat "$work/many.err"; echo "FAIL: replay of two logs"; exit 1; }
for n in in_a in_b; do
  cmp "$work/out1.log" "$work/many/$n.log" || { echo "FAIL: many/$n.log differs from the single replay"; exit 1; }
  [ -s "$work/many/$n.summary.json" ] || { echo "FAIL: no many/$n.summary.json"; exit 1; }
done
cp "$work/corrupt.log" "$work/many_bad.log"
rc=0
"$rimodo" replay --config "$cfg" "$work/in_a.log" "$work/many_bad.log" -o "$work/many2" 2> "$work/many2.err" || rc=$?
[ "$rc" = 4 ] || { echo "FAIL: many logs with a corrupt one exited $rc, want 4"; cat "$work/many2.err"; exit 1; }
cmp "$work/out1.log" "$work/many2/in_a.log" || { echo "FAIL: the good log of a batch with a bad one differs"; exit 1; }
echo "PASS: two logs (one gzip) in one call, --jobs 2, byte for byte their single replays; a bad one fails the call with 4"
