#!/usr/bin/env bash
# The second build of the test command (issue 14): every target with AddressSanitizer +
# UndefinedBehaviorSanitizer in build-asan/ (optimised, with debug info), then every CTest test
# on it, the fuzz target's bounded run included. Dependencies: scripts/install-deps.sh.
# The Python package is not built here: an ASan extension module needs libasan preloaded into
# the (uninstrumented) interpreter; pytest runs against the Release build (ctest -L python).
set -euo pipefail
cd "$(dirname "$0")/.."
# -O2 for the test run time, -g1 (line tables) for readable reports at less compile time than -g;
# NDEBUG as in Release (Eigen's bounds asserts would be a third build's job).
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" \
  -DJAMFAM_SANITIZE=ON -DJAMFAM_BUILD_BENCH=OFF -DJAMFAM_PYTHON=OFF >/dev/null
cmake --build build-asan -j"$(nproc)"
# Leaks inside third-party libraries that jamfam does not own are listed in
# tests/sanitizer/lsan.supp; any other leak, any memory error, any UB fails the test.
export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1"
export LSAN_OPTIONS="suppressions=$PWD/tests/sanitizer/lsan.supp:print_suppressions=0"
export UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1"
ctest --test-dir build-asan --output-on-failure -j"$(nproc)"
