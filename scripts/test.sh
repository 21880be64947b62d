#!/usr/bin/env bash
# Set-up, build and every test (GoogleTest through CTest). SANITIZE=1 builds into build-asan/
# with AddressSanitizer and UndefinedBehaviorSanitizer (no benchmarks) and runs the tests there.
# Extra arguments go to ctest (e.g. scripts/test.sh -R synth/; .ci/run passes -E for the slow
# ones under the sanitizers).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
if [ "${SANITIZE:-0}" = "1" ]; then
  export BUILD_DIR=build-asan
  export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  scripts/build.sh -DPALLET_SANITIZE=ON
else
  export BUILD_DIR=build
  scripts/build.sh
fi
cd "$BUILD_DIR"
ctest --output-on-failure -j"$(nproc)" "$@"
