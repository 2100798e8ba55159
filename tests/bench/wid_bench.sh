#!/usr/bin/env bash
# rimodo on WID's two real drives (issue 8): the accuracy table, per trial, against the RTK
# reference, and a plot of each trial (docs/wid-trialNN.svg with DOCS=1). Prints figures, asserts
# nothing. usage: wid_bench.sh BUILD_DIR [WID_DIR]
#   speed       RIMODO_SPEED against the RTK speed: RMSE, p95 (the radius found online)
#   radius      the rolling radius rimodo ends with (RIMODO_STATUS pages 1-2) against the 0.2925 m
#               fitted offline (meta.json; never given to rimodo)
#   DR          dead reckoning without GNSS, heading from the wheel difference, from the wheel
#               gyros' x/y yaw rate and from the car's yaw-rate sensor (body.csv as YAW_RATE): final and maximum position error, % of the distance, after
#               turning the start onto the truth by the first 20 m (no compass: the start heading
#               is unobservable); and, for reference only, with the offline radius
#   pose        with the degraded GNSS (the RTK fix + the simulator's consumer-receiver error): RMSE;
#               and that receiver's fixes alone against the reference
set -uo pipefail
build=$1
root=$(cd "$(dirname "$0")/../.." && pwd)
wid=${2:-${RIMODO_WID_DIR:-$root/../shared/data/wid}}
rimodo=$build/bin/rimodo
work=$build/bench-wid
if [ ! -f "$wid/trial02/wheels.csv" ]; then echo "no WID data at $wid"; exit 1; fi
mkdir -p "$work"
outage_rows=""
printf '\n| trial | speed RMSE m/s | speed p95 m/s | radius L / R m (vs 0.2925) | DR wheels final / max %% | DR x/y gyro final / max %% | DR yaw-rate sensor final / max %% | DR wheels, offline radius final / max %% | pose RMSE m | GNSS alone RMSE m |\n'
printf '|---|---|---|---|---|---|---|---|---|---|\n'
for trial in trial02 trial04; do
  d=$work/$trial
  "$rimodo" sim --from-wid "$wid/$trial" --seed 1 -o "$d" 2>/dev/null || { echo "$trial: sim --from-wid failed"; continue; }
  base=$(sed '/^\[heading\]/,/^$/d' "$d/rimodo.toml")
  "$rimodo" replay --config "$d/rimodo.toml" "$d/input.log" -o "$d/fused.log" 2>/dev/null
  ev=$("$rimodo" eval --truth "$d/truth.csv" --gnss "$d/input.log" "$d/fused.log" 2>&1)
  speed=$(grep 'speed RMSE' <<<"$ev" | awk '{print $3}')
  p95=$(grep 'speed p95' <<<"$ev" | awk '{print $4}')
  pose=$(grep 'position RMSE' <<<"$ev" | awk '{print $3}')
  gnss=$(grep 'GNSS alone RMSE' <<<"$ev" | awk '{print $4}')
  radii=$("$rimodo" decode --dbc "$root/dbc/rimodo.dbc" "$d/fused.log" 2>/dev/null |
          awk '/WHEEL_RADIUS_L_M/ { sub(/.*WHEEL_RADIUS_L_M: /, ""); l = $1 } /WHEEL_RADIUS_R_M/ { sub(/.*WHEEL_RADIUS_R_M: /, ""); r = $1 }
               END { printf "%.4f / %.4f (%+.1f / %+.1f %%)", l, r, 100 * (l / 0.2925 - 1), 100 * (r / 0.2925 - 1) }')
  dr() {  # heading radius -> "final / max"
    # Without GNSS: no graph, and no radius from the Doppler speed either.
    printf '%s\n[heading]\nsource = "%s"\n[gnss_speed]\nenabled = false\n' "$(sed "s/^radius_m = .*/radius_m = $2/; s/^use_compass = false/use_compass = false\nenabled = false/" <<<"$base")" "$1" > "$d/dr.toml"
    "$rimodo" replay --config "$d/dr.toml" "$d/input.log" -o "$d/dr_$1_$2.log" 2>/dev/null
    local e
    e=$("$rimodo" eval --align-start-m 20 --truth "$d/truth.csv" "$d/dr_$1_$2.log" 2>&1)
    echo "$(grep 'final position error' <<<"$e" | sed -nE 's/.*\(([0-9.]+) % of the distance\).*/\1/p') / $(grep -oE 'max position error [0-9.]+' <<<"$e" | awk '{print $4}')"
  }
  dr_w=$(dr wheels 0.3)
  dr_g=$(dr wheel_gyro 0.3)
  dr_y=$(dr yaw_rate 0.3)
  dr_ref=$(dr wheels 0.2925)
  printf '| %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |\n' "$trial" "$speed" "$p95" "$radii" "$dr_w" "$dr_g" "$dr_y" "$dr_ref" "$pose" "$gnss"
  # A synthesised 60 s GNSS outage (issue 17: <= 1 % of the distance driven in it): every GNSS frame
  # dropped from 66 s (after the synthesised receiver's own outage and multipath of seed 1), the map
  # pose's drift over it against the reference.
  "$rimodo" inject -c "$d/rimodo.toml" -f gnss-outage@66:60 "$d/input.log" -o "$d/outage.log" 2>/dev/null
  "$rimodo" replay --config "$d/rimodo.toml" "$d/outage.log" -o "$d/fused_outage.log" 2>/dev/null
  outage_rows+="| $trial | $("$rimodo" eval --truth "$d/truth.csv" --window 66:126 "$d/fused_outage.log" 2>&1 |
    sed -nE 's/.*error ([0-9.]+) m at its start, max ([0-9.]+) m in it; drift .* ([0-9.]+) m = ([0-9.]+) % of the ([0-9.]+) m driven.*/\5 | \1 | \2 | \3 | \4/p') |"$'\n'
  if [ "${DOCS:-0}" = 1 ]; then
    # The title from the data: "trial02 · 133 s · 527 m · ..." (the config for the speedometer's steps).
    "$rimodo" plot --config "$d/rimodo.toml" --truth "$d/truth.csv" --input "$d/input.log" --track "fused=$d/fused.log" \
      --track "DR (wheels)=$d/dr_wheels_0.3.log" -o "$root/docs/wid-$trial.svg" 2>/dev/null && echo "(plot: docs/wid-$trial.svg)"
  fi
done
printf '\n60 s GNSS outage (66-126 s), the map pose (rimodo eval --window 66:126):\n\n'
printf '| trial | driven in it m | error at its start m | max error in it m | drift m | drift %% of the distance |\n|---|---|---|---|---|---|\n'
printf '%s' "$outage_rows"
cat <<'EOF'

Targets (issue 8): speed RMSE <= 0.05 m/s on trial02; radius within 0.5 % by the end of trial02; DR <= 1 % of the
distance; pose RMSE <= 1.0 m with the degraded GNSS. trial04's RTK is degraded (noisy fixes): its reference speed
and path are noisier, which inflates every figure scored against it.
EOF
