#!/usr/bin/env bash
# `cmake --install` into a temporary prefix, then a program outside the project built
# against that tree twice, with find_package(sqgrasp) and with pkg-config, and run: it
# must find the synthetic sphere (tests/install/consumer). Also checks that every
# installed piece is where README "Install and run as a service" says.
#
#   install_test.sh BUILD_DIR SOURCE_DIR CXX
set -euo pipefail
build=$1 source=$2 cxx=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
prefix=$tmp/prefix

fail() { echo "install_test: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$prefix" > "$tmp/install.log" || {
  cat "$tmp/install.log" >&2; fail "cmake --install failed"; }

libdir=$(sed -n 's/^libdir=\${prefix}\///p' "$build/sqgrasp.pc")
for f in bin/sqgrasp bin/sqgrasp-drive-sim etc/sqgrasp/sqgrasp.yaml \
         lib/systemd/system/sqgrasp.service include/sqgrasp/pipeline/pipeline.hpp \
         include/sqgrasp/base/status.hpp "$libdir/libsqgrasp_pipeline.a" \
         "$libdir/cmake/sqgrasp/sqgrasp-config.cmake" "$libdir/pkgconfig/sqgrasp.pc" \
         share/doc/sqgrasp/LICENSE; do
  [ -e "$prefix/$f" ] || fail "not installed: $f"
done
# The installed unit names the installed binary and configuration.
unit=$prefix/lib/systemd/system/sqgrasp.service
grep -qx "ExecStart=$prefix/bin/sqgrasp run --config $prefix/etc/sqgrasp/sqgrasp.yaml" "$unit" ||
  fail "the installed unit's ExecStart is not the installed paths: $(grep ExecStart= "$unit")"
# The installed program runs; the default configuration is the project's.
[ "$("$prefix/bin/sqgrasp" version)" = "sqgrasp $(sed -n 's/^Version: //p' "$build/sqgrasp.pc")" ] ||
  fail "installed sqgrasp version does not print the project's version"
cmp -s "$prefix/etc/sqgrasp/sqgrasp.yaml" "$source/config/sqgrasp.yaml" ||
  fail "etc/sqgrasp/sqgrasp.yaml is not config/sqgrasp.yaml"

# 1. CMake: find_package(sqgrasp) with CMAKE_PREFIX_PATH.
cmake -S "$source/tests/install/consumer" -B "$tmp/cmake-build" -DCMAKE_BUILD_TYPE=Release \
  -DCMAKE_CXX_COMPILER="$cxx" -DCMAKE_PREFIX_PATH="$prefix" > "$tmp/cmake.log" 2>&1 || {
  cat "$tmp/cmake.log" >&2; fail "configuring the consumer with find_package failed"; }
cmake --build "$tmp/cmake-build" > "$tmp/cmake-build.log" 2>&1 || {
  cat "$tmp/cmake-build.log" >&2; fail "building the consumer with find_package failed"; }
out=$("$tmp/cmake-build/consumer") || fail "consumer (find_package): $out"
echo "find_package: $out"

# 2. pkg-config, the tree moved elsewhere first (the .pc is relative to its folder).
mv "$prefix" "$tmp/moved"
export PKG_CONFIG_PATH=$tmp/moved/$libdir/pkgconfig
flags=$(pkg-config --cflags --libs sqgrasp) || fail "pkg-config --cflags --libs sqgrasp failed"
# shellcheck disable=SC2086
"$cxx" -std=c++20 -O2 -o "$tmp/consumer-pc" "$source/tests/install/consumer/consumer.cpp" \
  $flags || fail "building the consumer with pkg-config ($flags) failed"
out=$("$tmp/consumer-pc") || fail "consumer (pkg-config): $out"
echo "pkg-config: $out"
