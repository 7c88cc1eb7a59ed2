#!/usr/bin/env bash
# `cmake --install` puts a working package where the interpreter finds it: install the build
# into a scratch prefix, then import from there (not from the build tree) and run one job.
# Usage: install_test.sh BUILD_DIR PYTHON SITE_DIR_RELATIVE_TO_PREFIX
set -euo pipefail
build=$1 py=$2 site=$3
prefix=$(mktemp -d)
trap 'rm -rf "$prefix"' EXIT
cmake --install "$build" --prefix "$prefix" >/dev/null
test -x "$prefix/bin/jamfam"
cd "$prefix"
PYTHONPATH="$prefix/$site" "$py" - "$prefix" <<'PY'
import sys, jamfam
assert jamfam.__file__.startswith(sys.argv[1]), jamfam.__file__
r = jamfam.jam(6, 0.1, range(2), threads=1)
assert len(r.packings) + len(r.failures) == 2 and jamfam.check(r.packings[0])["ok"]
print("installed package at", jamfam.__file__, "works")
PY
