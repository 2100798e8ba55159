#!/usr/bin/env bash
# The odom frame's drift (issue 17: <= 0.3 % of the distance on every simulated scenario, <= 1.5 % on
# WID), per heading source: RIMODO_ODOM scored by `rimodo eval` (turned onto the truth by its first
# 20 m; final and max error in % of the distance). Prints figures, asserts nothing.
# usage: odom_bench.sh BUILD_DIR [SEEDS] [WID_DIR]
#   scenarios  husky-loop with deploy/rimodo.toml, e2o-urban, e2o-rtk and long-cruise with
#              tests/bench/e2o.toml; seeds 1..SEEDS (3); the worst seed's max and the mean final
#   WID        trial02 and trial04 (sim --from-wid --seed 1, its rimodo.toml), GNSS in as shipped
#   sources    wheel_gyro (the wheel gyros' x/y), yaw_rate (the car's sensor), fused (the three,
#              estimator/heading_fusion.h)
set -uo pipefail
build=$1
seeds=${2:-3}
root=$(cd "$(dirname "$0")/../.." && pwd)
wid=${3:-${RIMODO_WID_DIR:-$root/../shared/data/wid}}
rimodo=$build/bin/rimodo
work=$build/bench-odom
sources="wheel_gyro yaw_rate fused"
mkdir -p "$work"
drift() {  # truth log -> "final max" (%)
  "$rimodo" eval --truth "$1" "$2" 2>&1 | sed -nE 's/.*odom drift .*\(([0-9.]+) % of the distance\), max [0-9.]+ m \(([0-9.]+) %\).*/\1 \2/p'
}
with_source() {  # config source -> a config with [heading] source = source
  sed '/^\[heading\]/,/^\[/{/^source = /d}' "$1" | awk -v s="$2" '{ print } /^\[heading\]/ { print "source = \"" s "\""; found = 1 } END { if (!found) print "\n[heading]\nsource = \"" s "\"" }'
}
one() {  # scenario config seed source -> writes its drift to a file
  local d=$work/$1-$3
  [ -f "$d/input.log" ] || "$rimodo" sim --scenario "$1" --seed "$3" -o "$d" >/dev/null 2>&1
  with_source "$2" "$4" > "$d/$4.toml"
  "$rimodo" replay --config "$d/$4.toml" "$d/input.log" -o "$d/$4.log" >/dev/null 2>&1
  drift "$d/truth.csv" "$d/$4.log" > "$d/$4.drift"
}
printf '\n| drive | heading source | final %% (mean) | max %% (worst) | seeds |\n|---|---|---|---|---|\n'
for pair in husky-loop:deploy/rimodo.toml e2o-urban:tests/bench/e2o.toml e2o-rtk:tests/bench/e2o.toml long-cruise:tests/bench/e2o.toml; do
  scen=${pair%%:*}; cfg=$root/${pair#*:}
  for seed in $(seq 1 "$seeds"); do   # the sims first (each source reads the same log)
    d=$work/$scen-$seed; [ -f "$d/input.log" ] || "$rimodo" sim --scenario "$scen" --seed "$seed" -o "$d" >/dev/null 2>&1
  done
  for src in $sources; do
    for seed in $(seq 1 "$seeds"); do one "$scen" "$cfg" "$seed" "$src" & done; wait
    cat "$work/$scen"-*/"$src.drift" | awk -v s="$scen" -v h="$src" -v n="$seeds" \
      '{ f += $1; if ($2 > m) m = $2; k++ } END { printf "| %s | %s | %.2f | %.2f | %d |\n", s, h, f / k, m, k }'
  done
done
if [ -f "$wid/trial02/wheels.csv" ]; then
  for trial in trial02 trial04; do
    d=$work/wid-$trial
    [ -f "$d/input.log" ] || "$rimodo" sim --from-wid "$wid/$trial" --seed 1 -o "$d" >/dev/null 2>&1
    for src in yaw_rate fused; do
      with_source "$d/rimodo.toml" "$src" > "$d/$src.toml"
      "$rimodo" replay --config "$d/$src.toml" "$d/input.log" -o "$d/$src.log" >/dev/null 2>&1
      read -r f m < <(drift "$d/truth.csv" "$d/$src.log")
      printf '| WID %s | %s | %s | %s | 1 |\n' "$trial" "$src" "$f" "$m"
    done
  done
else
  echo "(no WID data at $wid: its rows skipped)"
fi
