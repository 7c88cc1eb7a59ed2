#!/usr/bin/env bash
# Install dependencies (Debian packages) and build jamfam in build/ (Release).
# Extra arguments are passed to CMake's configure step (e.g. -DJAMFAM_BUILD_BENCH=ON).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release "$@" >/dev/null
cmake --build build -j"$(nproc)"
