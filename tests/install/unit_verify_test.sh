#!/usr/bin/env bash
# The installed systemd unit passes `systemd-analyze verify` against a staged install
# (DESTDIR): verify checks that ExecStart's program exists, so the tree it names is there.
# Without systemd-analyze: skipped (exit 77) on a developer's machine, a failure in CI
# (CI=true), where tools/bootstrap.sh installs Debian's systemd package for it.
#
#   unit_verify_test.sh BUILD_DIR
set -euo pipefail
build=$1
if ! command -v systemd-analyze > /dev/null; then
  if [ "${CI:-}" = "true" ]; then
    echo "unit_verify_test: systemd-analyze missing in CI (Debian package systemd)" >&2
    exit 1
  fi
  echo "unit_verify_test: skipped: no systemd-analyze (apt-get install systemd)" >&2
  exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
stage=$tmp/stage
prefix=/usr/local
DESTDIR=$stage cmake --install "$build" --prefix "$prefix" > "$tmp/install.log" || {
  cat "$tmp/install.log" >&2; echo "unit_verify_test: staged install failed" >&2; exit 1; }
unit=$stage$prefix/lib/systemd/system/sqgrasp.service
# The system's own units (sysinit.target, multi-user.target ...), which the unit's
# default dependencies name, into the stage as well.
mkdir -p "$stage/usr/lib/systemd"
cp -a /usr/lib/systemd/system "$stage/usr/lib/systemd/"
[ -f "$unit" ] || { echo "unit_verify_test: no unit at $unit" >&2; exit 1; }
# --root: the unit's paths (ExecStart, the configuration) are looked up inside the stage.
if ! systemd-analyze verify --root="$stage" "$unit" > "$tmp/verify.log" 2>&1 ||
   [ -s "$tmp/verify.log" ]; then
  cat "$tmp/verify.log" >&2
  echo "unit_verify_test: systemd-analyze verify reported the above" >&2
  exit 1
fi
echo "unit_verify_test: systemd-analyze verify: no findings on $prefix/lib/systemd/system/sqgrasp.service"
