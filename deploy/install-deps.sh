#!/usr/bin/env bash
# Installs every Debian 12 package rimodo needs to build, test and run, with apt-get only.
# Idempotent: packages already present are left alone and apt is not touched at all when
# nothing is missing. Run as root (or it re-runs itself under sudo).
set -euo pipefail

PACKAGES=(
  # toolchain
  build-essential g++ cmake ninja-build make pkg-config
  # math
  libeigen3-dev libceres-dev libgeographiclib-dev
  # I/O, config, CLI, logging
  libboost-dev libtomlplusplus-dev libcli11-dev libspdlog-dev libfmt-dev
  # the diagnostics tools: JSON, compressed logs, the live monitor, PNG plots (librsvg renders the SVG)
  nlohmann-json3-dev zlib1g-dev libzstd-dev libncurses-dev librsvg2-dev
  # systemd: sd_notify and the journal (libsystemd), systemd-analyze for the units' checks
  libsystemd-dev systemd
  # SecOC's AES-128-CMAC (libcrypto)
  libssl-dev
  # the Debian package: dpkg-shlibdeps, man pages from --help, lintian
  dpkg-dev help2man lintian file
  # tests and benchmarks
  googletest libgtest-dev libgmock-dev libbenchmark-dev time
  # fuzzing (libFuzzer): clang and its sanitizer runtimes
  clang libclang-rt-14-dev
  # CAN: tools, link setup, and a kernel with CAN modules for machines whose kernel has none
  can-utils iproute2 kmod user-mode-linux
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  SUDO="sudo"
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
echo "install-deps: done"
