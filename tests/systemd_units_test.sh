#!/usr/bin/env bash
# The daemons' systemd units: hardened to an exposure of at most 2.0 by `systemd-analyze security
# --offline=yes` (issue 18: 7.8 EXPOSED before), Type=notify with a watchdog, restarted always but
# for the command line's and the config's exit codes (2, 3), and started from /usr/bin.
#   tests/systemd_units_test.sh ROOT
set -euo pipefail
root=${1:?usage: systemd_units_test.sh ROOT}
if ! command -v systemd-analyze >/dev/null; then
  echo "systemd_units_test: SKIP: no systemd-analyze (deploy/install-deps.sh installs systemd)"
  exit 77
fi
failures=0
fail() { echo "FAIL: $*"; failures=$((failures+1)); }
for unit in rimodo.service rimodo-control.service; do
  file="$root/deploy/$unit"
  out=$(systemd-analyze security --offline=yes --no-pager "$file" 2>&1) || true
  level=$(printf '%s\n' "$out" | sed -n 's/.*Overall exposure level for [^:]*: \([0-9.]*\).*/\1/p')
  [ -n "$level" ] || { printf '%s\n' "$out" | tail -5; fail "$unit: no exposure level"; continue; }
  echo "$unit: exposure $level"
  awk -v l="$level" 'BEGIN { exit !(l <= 2.0) }' || fail "$unit: exposure $level > 2.0"
  for line in "Type=notify" "NotifyAccess=main" "Restart=always" "RestartPreventExitStatus=2 3" \
              "CapabilityBoundingSet=" "SystemCallFilter=@system-service" "MemoryDenyWriteExecute=yes" \
              "ProtectKernelTunables=yes" "ProtectKernelModules=yes" "ProtectKernelLogs=yes" \
              "RestrictNamespaces=yes" "LockPersonality=yes" "LimitRTTIME=1s:2s"; do
    grep -qxF "$line" "$file" || fail "$unit: no '$line'"
  done
  grep -qE '^WatchdogSec=[0-9]+' "$file" || fail "$unit: no WatchdogSec"
  grep -qE '^ExecStart=/usr/bin/rimodod ' "$file" || fail "$unit: ExecStart is not /usr/bin/rimodod"
done
# The exit codes it must not restart on are the documented ones (common/exit_code.h via the README).
grep -qE '^\| 2 \| usage \|' "$root/README.md" || fail "README: exit code 2 is not usage"
grep -qE '^\| 3 \| config \|' "$root/README.md" || fail "README: exit code 3 is not config"
if [ "$failures" != 0 ]; then echo "systemd_units_test: $failures FAILED"; exit 1; fi
echo "systemd_units_test: PASS"
