#!/usr/bin/env bash
# Installs the Debian packages sqgrasp needs (only those missing) and builds it into
# build/. Used by tools/run and tools/test; safe to run again (incremental).
#
#   tools/bootstrap.sh             the packages, then the Release build
#   tools/bootstrap.sh packages    the packages only (tools/test starts the sanitizer build
#                                  before the Release one)
set -euo pipefail
cd "$(dirname "$0")/.."
phase=${1:-all}
case "$phase" in all | packages) ;; *)
  echo "bootstrap: unknown phase '$phase' (packages, or none for packages and build)" >&2
  exit 2
  ;;
esac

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

[ "$phase" = packages ] && exit 0

BUILD_DIR=${SQGRASP_BUILD_DIR:-build}
# CI: warnings are errors, and no line tables (GCC generates the same code without them;
# they cost up to 30 % of a file's compile time: CMakeLists.txt, SQGRASP_DEBUG_INFO).
WERROR=OFF
DEBUG_INFO=ON
[ "${CI:-}" = "true" ] && WERROR=ON && DEBUG_INFO=OFF
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=Release -DSQGRASP_WERROR="$WERROR" \
  -DSQGRASP_DEBUG_INFO="$DEBUG_INFO" >&2
cmake --build "$BUILD_DIR" -j"$(nproc)" >&2
