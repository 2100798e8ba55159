#!/usr/bin/env bash
# The Debian package (deploy/packaging.cmake): built with CPack from BUILD, unpacked into a scratch
# root with dpkg-deb -x, and the installed binaries run from there: the files where Debian wants
# them, the configs as conffiles, the man pages, the bash completion completing, lintian without
# an error.   usage: package_test.sh BUILD WORK
set -euo pipefail
build=$(cd "${1:?usage: package_test.sh BUILD WORK}" && pwd)
work=${2:?usage: package_test.sh BUILD WORK}
rm -rf "$work" && mkdir -p "$work"
failures=0
fail() { echo "FAIL: $*"; failures=$((failures+1)); }

cmake --build "$build" --target package_docs >/dev/null
(cd "$work" && cpack --config "$build/CPackConfig.cmake" -G DEB -B "$work/out" >"$work/cpack.log" 2>&1) ||
  { cat "$work/cpack.log"; echo "FAIL: cpack"; exit 1; }
deb=$(ls "$work"/out/rimodo_*.deb)
echo "package: $(basename "$deb"), $(stat -c %s "$deb") bytes"
root="$work/root"
dpkg-deb -x "$deb" "$root"
dpkg-deb -e "$deb" "$work/control"

for f in usr/bin/rimodo usr/bin/rimodo-full usr/bin/rimodod lib/systemd/system/rimodo.service lib/systemd/system/rimodo-control.service \
         lib/systemd/system/rimodo-can@.service etc/rimodo/rimodo.toml etc/rimodo/rimodo-control.toml \
         usr/libexec/rimodo/can-link-setup.sh usr/share/rimodo/networkd/80-rimodo-can.network \
         usr/share/man/man1/rimodo.1.gz usr/share/man/man1/rimodod.1.gz usr/share/man/man1/rimodo-full.1.gz \
         usr/share/bash-completion/completions/rimodo usr/share/bash-completion/completions/rimodod \
         usr/share/doc/rimodo/copyright usr/share/doc/rimodo/changelog.gz; do
  [ -e "$root/$f" ] || fail "not in the package: /$f"
done
[ -x "$root/usr/libexec/rimodo/can-link-setup.sh" ] || fail "can-link-setup.sh is not executable"
grep -qx "/etc/rimodo/rimodo.toml" "$work/control/conffiles" || fail "rimodo.toml is not a conffile"
grep -qx "/etc/rimodo/rimodo-control.toml" "$work/control/conffiles" || fail "rimodo-control.toml is not a conffile"
grep -q "^Depends: .*libsystemd0" "$work/control/control" || fail "Depends lacks libsystemd0 (dpkg-shlibdeps)"
# The units start what the package installs.
grep -q "^ExecStart=/usr/bin/rimodod run --config /etc/rimodo/rimodo.toml$" "$root/lib/systemd/system/rimodo.service" ||
  fail "rimodo.service does not start /usr/bin/rimodod with /etc/rimodo/rimodo.toml"
grep -q "^ExecStart=/usr/libexec/rimodo/can-link-setup.sh %i$" "$root/lib/systemd/system/rimodo-can@.service" ||
  fail "rimodo-can@.service does not run the installed script"

# The installed binaries run, stripped, with the config the package ships.
version=$("$root/usr/bin/rimodo" --version) || fail "installed rimodo --version"
[ "$version" = "rimodo $(sed -n 's/^project(rimodo VERSION \([0-9.]*\).*/\1/p' "$(dirname "$0")/../CMakeLists.txt")" ] ||
  fail "installed rimodo says '$version'"
"$root/usr/bin/rimodod" --version >/dev/null || fail "installed rimodod --version"
# (Outputs are taken whole before grep -q: with pipefail, grep leaving early would fail the writer.)
kind=$(file -b "$root/usr/bin/rimodod" 2>/dev/null || true)
case "$kind" in *"not stripped"*) fail "rimodod is not stripped" ;; esac
"$root/usr/bin/rimodo" sim --scenario husky-straight --seed 3 -o "$work/sim" >/dev/null 2>&1 || fail "installed rimodo sim"
"$root/usr/bin/rimodo" replay --config "$root/etc/rimodo/rimodo.toml" "$work/sim/input.log" -o "$work/out.log" \
  >/dev/null 2>"$work/replay.err" || { cat "$work/replay.err"; fail "installed rimodo replay with /etc/rimodo/rimodo.toml"; }
[ -s "$work/out.log" ] || fail "the installed replay wrote nothing"
# The front end runs dbc check itself (sim and replay above went through it to rimodo-full); with
# rimodo-full gone, dbc check still runs and every other command fails with a message, not silently.
printf 'BO_ 1 M: 1 X\n SG_ S : 0|8@1+ (1,0) [0|0] "" X\n' > "$work/one.dbc"
check=$("$root/usr/bin/rimodo" dbc check "$work/one.dbc") || fail "installed rimodo dbc check"
grep -q "1 messages, 1 signals, 0 warnings" <<<"$check" || fail "installed rimodo dbc check says '$check'"
mkdir -p "$work/alone" && cp "$root/usr/bin/rimodo" "$work/alone/rimodo"
"$work/alone/rimodo" dbc check "$work/one.dbc" >/dev/null || fail "rimodo dbc check without rimodo-full next to it"
rc=0; "$work/alone/rimodo" --version >/dev/null 2>"$work/alone.err" || rc=$?
[ "$rc" = 1 ] && grep -q "rimodo-full" "$work/alone.err" ||
  fail "rimodo --version without rimodo-full: exit $rc, '$(cat "$work/alone.err")' (want 1, naming rimodo-full)"
# The man pages are man pages of these binaries.
man_rimodod=$(zcat "$root/usr/share/man/man1/rimodod.1.gz")
man_rimodo=$(zcat "$root/usr/share/man/man1/rimodo.1.gz")
grep -q '^\.TH RIMODOD "1"' <<<"$man_rimodod" || fail "rimodod.1 has no .TH RIMODOD 1"
grep -q 'replay' <<<"$man_rimodo" || fail "rimodo.1 does not name replay"

# The completion, with bash-completion's two helpers stubbed: the words come from --help.
complete_words() {
  PATH="$root/usr/bin:$PATH" bash -c '
    _init_completion() { words=("${COMP_WORDS[@]}"); cword=$COMP_CWORD; cur=${words[cword]}; prev=${words[cword-1]}; }
    _filedir() { :; }
    source "$1"; shift
    COMP_WORDS=("$@"); COMP_CWORD=$(($# - 1))
    _rimodo
    printf "%s\n" "${COMPREPLY[@]}"' _ "$root/usr/share/bash-completion/completions/rimodo" "$@"
}
words=$(complete_words rimodo re)
grep -qx replay <<<"$words" || fail "completion: 'rimodo re' gives '$words', not replay"
words=$(complete_words rimodo replay --con)
grep -qx -- --config <<<"$words" || fail "completion: 'rimodo replay --con' gives '$words', not --config"
words=$(complete_words rimodod "")
grep -qx control <<<"$words" || fail "completion: 'rimodod' gives '$words', not control"
grep -qx sim <<<"$words" && fail "completion: rimodod offers sim, which it does not have"

if command -v lintian >/dev/null; then
  lintian --tag-display-limit 0 "$deb" > "$work/lintian.txt" 2>&1 || true
  grep -v "root privileges" "$work/lintian.txt" | sed 's/^/lintian: /' || true
  if grep -q "^E: " "$work/lintian.txt"; then fail "lintian reports errors"; fi
else
  fail "no lintian (deploy/install-deps.sh installs it)"
fi
if [ "$failures" != 0 ]; then echo "package_test: $failures FAILED"; exit 1; fi
echo "package_test: PASS"
