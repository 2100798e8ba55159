#!/usr/bin/env bash
# Builds the libFuzzer targets (clang) and runs each for a bounded time, seeded from the DBC corpus
# (../shared/corpus/dbc, else the project's own DBCs) and a few candump lines.
#   tests/fuzz/run-fuzzers.sh [BUILD_DIR] [SECONDS_EACH]
# Fails if a fuzzer finds a crash, a leak or undefined behaviour (its reproducer is kept in
# BUILD_DIR/artifacts/).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build-fuzz}
seconds=${2:-60}
jobs=${JOBS:-2}

# The config and truth fuzzers link the main build's libraries (RIMODO_BUILD, default build/).
cmake -S "$here" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DRIMODO_BUILD="${RIMODO_BUILD:-$root/build}" >/dev/null
cmake --build "$build" -j "$jobs"

work="$build/work"
rm -rf "$work"
mkdir -p "$work/dbc-seeds" "$work/dbc-corpus" "$work/candump-seeds" "$work/candump-corpus" "$build/artifacts" \
  "$work/config-seeds" "$work/config-corpus" "$work/truth-seeds" "$work/truth-corpus"

shared="$root/../shared/corpus"
n=0
if [ -d "$shared/dbc" ]; then
  while IFS= read -r -d '' f; do
    # libFuzzer's -max_len keeps inputs small; seed with the small files (the big ones add time, not paths).
    if [ "$(stat -c %s "$f")" -le 16384 ]; then cp "$f" "$work/dbc-seeds/$(echo "$f" | md5sum | cut -c1-12).dbc"; n=$((n+1)); fi
  done < <(find "$shared/dbc" -name '*.dbc' -print0)
fi
while IFS= read -r -d '' f; do
  cp "$f" "$work/dbc-seeds/own-$(basename "$f")"; n=$((n+1))
done < <(find "$root/dbc" -name '*.dbc' -print0)
echo "fuzz: $n DBC seeds"

i=0
seed_line() { i=$((i+1)); printf '%s' "$1" > "$work/candump-seeds/line$i"; }
seed_line '(1670001953.613500) can0 109#000100FFFFFF0F3D'
seed_line '(1670001953.613500) can0 12345678#00'
seed_line '(1670001953.613500) vcan0 123#R'
seed_line '(1670001953.613500) vcan0 123#R8_C'
seed_line '(1670001953.613500123) can1 123##1DEADBEEF00112233445566778899AABBCCDDEEFF'
seed_line '(1670001953.613500) can0 123#1122334455667788_C'
seed_line '(0000000001.000000) can0 00000124##3000102030405060708090A0B0C0D0E0F101112131415161718191A1B1C1D1E1F202122232425262728292A2B2C2D2E2F303132333435363738393A3B3C3D3E3F'
seed_line '(1.000000) can0 20000080#00000000000000'
seed_line '(1670001953.613500)   can0 123#01 R'
seed_line 'DROPCOUNT: dropped 1 CAN frame on '"'"'can0'"'"' socket (total drops 1)'
if [ -f "$shared/logs/kona-ev/2019-pcan-ccan-power-off-on-ready-off.log" ]; then
  head -n 20 "$shared/logs/kona-ev/2019-pcan-ccan-power-off-on-ready-off.log" | while IFS= read -r l; do seed_line "$l"; done
fi

# Config seeds: the shipped and bench configs, and a few small ones.
for f in "$root"/deploy/*.toml "$root"/tests/bench/*.toml; do
  [ -f "$f" ] && cp "$f" "$work/config-seeds/$(basename "$f")"
done
printf '[can]\ninterfaces = ["can0"]\n' > "$work/config-seeds/small.toml"
printf '[heading]\nsource = "fused"\n[vehicle]\nspeedometer_scale = 1.02\n' > "$work/config-seeds/heading.toml"
printf '[wheels.left]\nradius_m = 0.33\n[localization]\ngnss_loss = "huber"\n' > "$work/config-seeds/wheels.toml"
# truth.csv seeds, as `rimodo sim` writes them.
printf 't_s,x_m,y_m,yaw_rad,speed_mps\n0,0,0,0,0\n0.01,0.001,0,0.0001,0.1\n' > "$work/truth-seeds/plain.csv"
printf 't_s,x_m,y_m,yaw_rad,speed_mps,bias_l_radps,bias_r_radps,lat_deg,lon_deg\n0,0,0,0,0,0.01,-0.01,48.1,11.5\n1,1,0.5,0.2,1.1,0.01,-0.01,48.10001,11.50001\n1.5,1.4,0.7,0.3,1.2,0.011,-0.01,48.10002,11.50002\n' > "$work/truth-seeds/full.csv"
echo "fuzz: $(ls "$work/config-seeds" | wc -l) config seeds, $(ls "$work/truth-seeds" | wc -l) truth seeds"

run() {
  local name=$1 corpus=$2 seeds=$3 max_len=$4
  echo "fuzz: $name for ${seconds}s"
  local log="$build/$name.log"
  if ! ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
      "$build/bin/$name" -max_total_time="$seconds" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 \
      -print_final_stats=1 -artifact_prefix="$build/artifacts/$name-" "$corpus" "$seeds" >"$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz: $name FAILED (log: $log, reproducer in $build/artifacts/)" >&2
    return 1
  fi
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|Done [0-9]+ runs" "$log" | sed "s/^/fuzz: $name: /"
}
run dbc_parser_fuzzer "$work/dbc-corpus" "$work/dbc-seeds" 16384
run candump_line_fuzzer "$work/candump-corpus" "$work/candump-seeds" 256
run config_fuzzer "$work/config-corpus" "$work/config-seeds" 16384
run truth_fuzzer "$work/truth-corpus" "$work/truth-seeds" 4096
echo "fuzz: no crash, no leak, no undefined behaviour"
