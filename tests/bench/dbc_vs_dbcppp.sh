#!/bin/bash
# rimodo's DBC engine against dbcppp (MIT, ../shared/baselines/dbcppp), both measured in this run on
# this machine with the same harness design (best of 30 decodes of the Kona EV log, best of 15
# parses): prints each program's line and the ratio. Skips when ../shared is absent.
# Usage: dbc_vs_dbcppp.sh BUILD   (BUILD/bin/dbc_vs_dbcppp must be built; dbcppp is built into
# BUILD/dbcppp once, ~2 min, and again only if missing)
set -eu
build=$(cd "${1:?usage: dbc_vs_dbcppp.sh BUILD}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
shared=$root/../shared
baseline=$shared/baselines/dbcppp
kona=$shared/corpus/logs/kona-ev
opendbc=$shared/corpus/dbc/opendbc
if [ ! -f "$baseline/build.sh" ] || [ ! -d "$kona" ] || [ ! -d "$opendbc" ]; then
  echo "dbc_vs_dbcppp: $shared (dbcppp and the corpus) not found: skipping the comparison with dbcppp"
  exit 0
fi
out=$build/dbcppp
if [ ! -x "$out/decode_bench" ] || [ ! -x "$out/parse_bench" ]; then
  echo "building dbcppp into $out (once) ..."
  bash "$baseline/build.sh" "$out" >/dev/null
fi

# dbcppp's grammar wants BS_: and BU_: before the first message; the Kona DBCs have neither. Copies
# with the empty statements added (rimodo reads the originals: it does not need them).
mkdir -p "$out/kona"
for f in pcan ccan bcan; do
  awk '!done && /^(BS_|BU_) *:/ { sub(/ *:.*/, "", $1); seen[$1] = 1 }
       !done && /^(VAL_TABLE_|BO_) / { if (!seen["BS_"]) print "BS_:\n"; if (!seen["BU_"]) print "BU_: XXX\n"; done = 1 }
       { print }' "$kona/$f.dbc" >"$out/kona/$f.dbc"
done

log=$kona/2019-pcan-ccan-power-off-on-ready-off.log
rounds=${DBC_BENCH_ROUNDS:-3}
best_ms() { sed -n 's/.*best \([0-9.]*\) ms.*/\1/p'; }
# The two programs alternately, `rounds` times each; the line with the best time of each. On a
# machine shared with other builds one run of either can be unlucky.
compare() {  # what, rimodo command..., --, dbcppp command...
  local what=$1; shift
  local r=() d=() best_r="" best_d="" line
  while [ "$1" != "--" ]; do r+=("$1"); shift; done; shift; d=("$@")
  for ((k = 0; k < rounds; ++k)); do
    line=$("${r[@]}"); if [ -z "$best_r" ] || awk -v a="$(echo "$line" | best_ms)" -v b="$(echo "$best_r" | best_ms)" 'BEGIN { exit !(a < b) }'; then best_r=$line; fi
    line=$("${d[@]}"); if [ -z "$best_d" ] || awk -v a="$(echo "$line" | best_ms)" -v b="$(echo "$best_d" | best_ms)" 'BEGIN { exit !(a < b) }'; then best_d=$line; fi
  done
  echo "$best_r"; echo "$best_d"
  awk -v what="$what" -v a="$(echo "$best_r" | best_ms)" -v b="$(echo "$best_d" | best_ms)" \
    'BEGIN { printf "%s: rimodo %.2f ms, dbcppp %.2f ms: rimodo is %.2fx dbcppp\n", what, a, b, b / a }'
}

echo "== DBC engine against dbcppp (same run; best of 30 decodes / 15 parses, best of $rounds runs each; ratio = dbcppp time / rimodo time) =="
compare "decode Kona EV log" "$build/bin/dbc_vs_dbcppp" decode "$log" "$kona/pcan.dbc" "$kona/ccan.dbc" "$kona/bcan.dbc" \
  -- "$out/decode_bench" "$log" "$out/kona/pcan.dbc" "$out/kona/ccan.dbc" "$out/kona/bcan.dbc"
for f in ford_lincoln_base_pt vw_mqb; do
  compare "parse $f.dbc" "$build/bin/dbc_vs_dbcppp" parse "$opendbc/$f.dbc" -- "$out/parse_bench" "$opendbc/$f.dbc"
done
