#!/usr/bin/env bash
# Runs the whole test suite: set-up and build if needed, then CTest with the standard summary.
set -euo pipefail
cd "$(dirname "$0")/.."
"$(dirname "$0")/setup.sh"
cd build
ctest --output-on-failure -j "${GRASP_TEST_JOBS:-2}" "$@"
