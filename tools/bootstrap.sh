#!/usr/bin/env bash
# Installs the Debian packages sqgrasp needs (only those missing) and builds it into
# build/. Used by tools/run and tools/test; safe to run again (incremental).
set -euo pipefail
cd "$(dirname "$0")/.."

# The one list of build dependencies, all from Debian 12's archive. systemd: its
# systemd-analyze verifies the unit (tests/install); qemu-system-x86 and cpio: tools/vcan-test.
PACKAGES=(build-essential cmake pkg-config libeigen3-dev libyaml-cpp-dev liblzf-dev libpng-dev
          libgtest-dev libgmock-dev libfreenect-dev libfreenect0.5 clang-format
          systemd qemu-system-x86 cpio libsystemd-dev
          clang-14 libclang-rt-14-dev lld-14)  # the sanitizer build, libFuzzer (tools/test)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing ${missing[*]}" >&2
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq >&2 || true
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}" >&2
fi

BUILD_DIR=${SQGRASP_BUILD_DIR:-build}
WERROR=OFF
[ "${CI:-}" = "true" ] && WERROR=ON
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DSQGRASP_WERROR="$WERROR" >&2
cmake --build "$BUILD_DIR" -j"$(nproc)" >&2
