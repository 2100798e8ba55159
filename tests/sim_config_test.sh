#!/usr/bin/env bash
# The first replay is right: `rimodo sim` writes DIR/rimodo.toml for its scenario's car, and a
# replay with it is accurate on the Husky and on the e2o, where the only sample config (the
# Husky's, deploy/rimodo.toml) is metres per second off (issue 19's first-hour trap).
# usage: sim_config_test.sh RIMODO SOURCE_DIR WORKDIR
set -euo pipefail
rimodo=$1
root=$2
work=$3
rm -rf "$work" && mkdir -p "$work"
fail() { echo "FAIL: $*"; exit 1; }
field() { sed -nE "s/.*\"$1\":(-?[0-9.e+-]+|null).*/\1/p" "$2"; }
ok() { awk "BEGIN { exit !($*) }"; }

for scenario in husky-straight e2o-urban; do
  d=$work/$scenario
  "$rimodo" sim --scenario "$scenario" --seed 3 -o "$d" 2>/dev/null
  [ -f "$d/rimodo.toml" ] || fail "$scenario: sim wrote no rimodo.toml"
  "$rimodo" replay --config "$d/rimodo.toml" "$d/input.log" -o "$d/out.log" 2>"$d/replay.err" ||
    { cat "$d/replay.err"; fail "$scenario: replay with its own rimodo.toml failed"; }
  "$rimodo" eval --json --truth "$d/truth.csv" --speedometer "$d/input.log" "$d/out.log" > "$d/eval.json" 2>/dev/null
  rmse=$(field speed_rmse_mps "$d/eval.json")
  eval "rmse_${scenario//-/_}=$rmse"
  speedo=$(field speedometer_speed_rmse_mps "$d/eval.json")
  echo "$scenario with its rimodo.toml: speed RMSE $rmse m/s (the speedometer alone $speedo)"
  ok "$rmse < 0.08" || fail "$scenario: speed RMSE $rmse m/s with its own config"
  ok "$rmse < $speedo / 2" || fail "$scenario: rimodo ($rmse) is not well ahead of the speedometer alone ($speedo)"
done
# make demo's verdict (tests/demo/side_by_side.sh) on this replay: every row, with figures.
table=$(bash "$root/tests/demo/side_by_side.sh" "$rimodo" "$work/e2o-urban/truth.csv" "$work/e2o-urban/input.log" "$work/e2o-urban/out.log")
echo "$table"
for row in "speed RMSE \(m/s\) +[0-9.]+ +[0-9.]+ +[0-9.]+$" "position RMSE \(m\) +[0-9.]+ +[0-9.]+$" \
           "odom drift \(% of the distance\) +[0-9.]+ +[0-9.]+$"; do
  grep -qE "^$row" <<<"$table" || fail "the demo's table has no row '$row'"
done
grep -q '^radius_m = 0.28$' "$work/e2o-urban/rimodo.toml" || fail "the e2o's config has not its radius"
grep -q '^source = "yaw_rate"$' "$work/e2o-urban/rimodo.toml" || fail "the e2o's config has not the yaw-rate heading"

# The trap itself: the e2o replayed with the Husky's config is far off (so the check above means something).
d=$work/e2o-urban
"$rimodo" replay --config "$root/deploy/rimodo.toml" "$d/input.log" -o "$d/husky.log" 2>/dev/null
"$rimodo" eval --json --truth "$d/truth.csv" "$d/husky.log" > "$d/husky.json" 2>/dev/null || true
wrong=$(field speed_rmse_mps "$d/husky.json")
echo "e2o-urban with the Husky's config: speed RMSE ${wrong:-none} m/s, odom drift $(field odom_final_error_pct "$d/husky.json") %"
[ -z "$wrong" ] || [ "$wrong" = null ] || ok "$wrong > 3 * $rmse_e2o_urban" ||
  fail "the Husky's config on the e2o ($wrong m/s) is not clearly worse than its own ($rmse_e2o_urban): the test proves nothing"
echo "PASS"
