#!/usr/bin/env bash
# The README's test command: install dependencies, build, run every test (CTest); then the
# second build with AddressSanitizer + UndefinedBehaviorSanitizer, running every test again,
# the bounded fuzz run included (scripts/sanitize.sh). JAMFAM_SKIP_SANITIZE=1 skips the second
# build for a quick local run (CI never sets it).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
if [ "${JAMFAM_SKIP_SANITIZE:-0}" != 1 ]; then
  scripts/sanitize.sh
fi
