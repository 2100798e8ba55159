#!/bin/bash
# A whole `rimodo dbc check` of ford_lincoln_base_pt.dbc as a process (issue 20: under 30 ms), next to
# `rimodo --help` (which rimodo hands to rimodo-full: the start of the binary with every subcommand),
# rimodo-full --help and the same check run by rimodo-full (what rimodo was): each the best of N
# runs' wall time, the runs interleaved, with the machine it ran on. Skips when ../shared is absent.
# Usage: dbc_launch_bench.sh BUILD [N]   (BUILD/bin/rimodo and rimodo-full must be built; N: 30)
set -eu
build=$(cd "${1:?usage: dbc_launch_bench.sh BUILD [N]}" && pwd)
runs=${2:-30}
root=$(cd "$(dirname "$0")/../.." && pwd)
ford=$root/../shared/corpus/dbc/opendbc/ford_lincoln_base_pt.dbc
if [ ! -f "$ford" ]; then
  echo "dbc_launch_bench: $ford not found: skipping"
  exit 0
fi
rimodo=$build/bin/rimodo full=$build/bin/rimodo-full
"$rimodo" dbc check "$ford" >/dev/null  # the files in the page cache

# best_NAME = the least of itself and one run's wall microseconds (bash's clock around the fork and
# the exit; in this shell, not a $(...) subshell, whose own fork would be counted too).
run() {
  local name=$1 t0 t1 t; shift
  t0=$EPOCHREALTIME
  "$@" >/dev/null 2>&1 || true
  t1=$EPOCHREALTIME
  t=$(( ${t1/./} - ${t0/./} ))
  (( t < best_$name )) && printf -v "best_$name" %d "$t"
  return 0
}
best_check=999999999 best_full=999999999 best_help=999999999 best_fullhelp=999999999
for ((k = 0; k < runs; ++k)); do
  run check "$rimodo" dbc check "$ford"
  run full "$full" dbc check "$ford"
  run help "$rimodo" --help
  run fullhelp "$full" --help
done
ms() { awk -v us="$1" 'BEGIN { printf "%.1f", us / 1000 }'; }
cpu=$(sed -n 's/^model name[[:space:]]*: //p' /proc/cpuinfo | head -n 1)
echo "== dbc check as a process (best of $runs wall, runs interleaved; $(nproc) cores, ${cpu:-unknown CPU}, load average $(cut -d' ' -f1-3 /proc/loadavg)) =="
printf "rimodo dbc check ford_lincoln_base_pt.dbc: %s ms (ldd lists %d libraries; target < 30 ms)\n" \
  "$(ms "$best_check")" "$(ldd "$rimodo" | wc -l)"
printf "rimodo-full dbc check ford_lincoln_base_pt.dbc: %s ms (ldd lists %d libraries)\n" \
  "$(ms "$best_full")" "$(ldd "$full" | wc -l)"
printf "rimodo --help (runs rimodo-full): %s ms; rimodo-full --help: %s ms\n" "$(ms "$best_help")" "$(ms "$best_fullhelp")"
