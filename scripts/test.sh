#!/usr/bin/env bash
# The README's test command: install dependencies, build, run every test (CTest).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
