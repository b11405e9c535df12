#!/usr/bin/env bash
# The main job on an embedded default. Until training lands (issue: Training), it builds and
# reports the version and the architecture summary; it never pretends to train.
set -euo pipefail
cd "$(dirname "$0")/.."
"$(dirname "$0")/setup.sh" >/dev/null
./build/grasp --version
if ./build/grasp info --help >/dev/null 2>&1; then ./build/grasp info --arch ginnet; fi
