#!/usr/bin/env bash
# The demo's verdict, side by side: rimodo's speed against the car's speedometer alone and the
# wheel IMUs alone, its map position against the GNSS receiver alone, and its odom drift, all
# scored by `rimodo eval` against the simulator's truth over the same drive.
# usage: side_by_side.sh RIMODO TRUTH.csv INPUT.log OUTPUT.log [--input]
#   --input: OUTPUT.log is a bus recording (its clock aligned to the input's by the input's frames)
set -euo pipefail
rimodo=$1 truth=$2 input=$3 output=$4
align=()
[ "${5:-}" = --input ] && align=(--input "$input")
j=$("$rimodo" eval --json --truth "$truth" "${align[@]}" --gnss "$input" --speedometer "$input" "$output" 2>/dev/null | tail -n 1)
field() { printf '%s' "$j" | sed -nE "s/.*\"$1\":(-?[0-9.e+-]+|null).*/\1/p"; }
num() { local v; v=$(field "$1"); [ -z "$v" ] || [ "$v" = null ] && { echo "-"; return; }; awk -v v="$v" -v f="$2" 'BEGIN { printf f, v }'; }
printf '\n%-34s %-14s %-20s %s\n' "" "rimodo" "speedometer alone" "wheel IMUs alone"
printf '%-34s %-14s %-20s %s\n' "speed RMSE (m/s)" "$(num speed_rmse_mps %.4f)" "$(num speedometer_speed_rmse_mps %.4f)" \
  "$(num wheels_speed_rmse_mps %.4f)"
printf '%-34s %-14s %s\n' "" "rimodo (map)" "GNSS receiver alone"
printf '%-34s %-14s %s\n' "position RMSE (m)" "$(num position_rmse_m %.3f)" "$(num gnss_rmse_m %.3f)"
printf '%-34s %-14s %s\n' "" "final" "max"
printf '%-34s %-14s %s\n' "odom drift (% of the distance)" "$(num odom_final_error_pct %.2f)" "$(num odom_max_error_pct %.2f)"
printf '%-34s %-14s %s\n' "map pose error (% of the distance)" "$(num dr_final_error_pct %.2f)" "$(num dr_max_error_pct %.2f)"
printf '(%s m driven; the map pose follows the GNSS, so its %% is the receiver'"'"'s error, not a drift;\n the odom row is the dead reckoning the paper scores: its 1.5 %%)\n' "$(num distance_m %.0f)"
