#!/usr/bin/env bash
# Runs the whole test suite: set-up and build if needed, then CTest with the standard summary.
#
#   scripts/test.sh [CTEST ARGS...]             the Release build in build/
#   scripts/test.sh --sanitize [CTEST ARGS...]  an ASan + UBSan build in build-sanitize/ (any report fails
#                                               the test that caused it; slower: for a recorded run, not CI)
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ ${1:-} == --sanitize ]]; then
  shift
  GRASP_SKIP_BUILD=1 "$(dirname "$0")/setup.sh"  # the packages only
  flags="-fsanitize=address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer"
  cmake -S . -B build-sanitize -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS="$flags" \
    -DCMAKE_EXE_LINKER_FLAGS="-fsanitize=address,undefined"
  cmake --build build-sanitize -j "${GRASP_JOBS:-$(nproc)}"
  cd build-sanitize
  export ASAN_OPTIONS=${ASAN_OPTIONS:-abort_on_error=1}
  export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
  ctest --output-on-failure -j "${GRASP_TEST_JOBS:-2}" "$@"
  exit
fi
"$(dirname "$0")/setup.sh"
cd build
ctest --output-on-failure -j "${GRASP_TEST_JOBS:-2}" "$@"
