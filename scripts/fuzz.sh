#!/usr/bin/env bash
# Builds one libFuzzer target with clang (-fsanitize=fuzzer,address,undefined) and runs it.
set -euo pipefail
cd "$(dirname "$0")/.."

usage() {
  cat >&2 <<EOF
usage: scripts/fuzz.sh TARGET SECONDS   build fuzz_TARGET in build-fuzz/ (clang, ASan+UBSan) and fuzz it
       scripts/fuzz.sh --list           the target names, one a line (tests/fuzz/fuzz_TARGET.cpp)

Seeds are read from tests/fuzz/corpus/TARGET (never written); new inputs go to build-fuzz/corpus/TARGET,
crashes/leaks/timeouts to build-fuzz/artifacts/TARGET/. Exits non-zero on a crash, a leak, a sanitizer
report, an uncaught exception other than grasp::Error, an input slower than 10 s, or more than 2 GB.
Installs the Debian packages it needs (clang, libclang-rt-14-dev, libomp-dev) with apt-get when missing,
as scripts/setup.sh does. Environment: GRASP_JOBS (build jobs, default 2), FUZZ_ARGS (extra libFuzzer flags).
EOF
  exit 2
}

list_targets() {
  for f in tests/fuzz/fuzz_*.cpp; do
    f=${f##*/fuzz_}
    echo "${f%.cpp}"
  done
}

if [ "$#" -eq 1 ] && [ "$1" = "--list" ]; then
  list_targets
  exit 0
fi
[ "$#" -eq 2 ] || usage
TARGET=$1
SECONDS_TO_RUN=$2
list_targets | grep -qx -- "$TARGET" || { echo "fuzz: unknown target '$TARGET' (known: $(list_targets | tr '\n' ' '))" >&2; usage; }
[[ "$SECONDS_TO_RUN" =~ ^[1-9][0-9]*$ ]] || { echo "fuzz: SECONDS must be a positive integer, got '$SECONDS_TO_RUN'" >&2; usage; }

# The project's packages plus the compiler and the libFuzzer runtime, installed by scripts/setup.sh.
GRASP_SKIP_BUILD=1 GRASP_EXTRA_PACKAGES="clang libclang-rt-14-dev libomp-dev" scripts/setup.sh

BUILD=build-fuzz
JOBS="${GRASP_JOBS:-2}"
if [ ! -f "$BUILD/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DGRASP_FUZZ=ON \
    -DGRASP_BUILD_TESTS=OFF -DGRASP_BUILD_BENCH=OFF >/dev/null
fi
cmake --build "$BUILD" -j "$JOBS" --target "fuzz_$TARGET"

SEEDS="tests/fuzz/corpus/$TARGET"
WORK="$BUILD/corpus/$TARGET"
ARTIFACTS="$BUILD/artifacts/$TARGET/"
mkdir -p "$WORK" "$ARTIFACTS"
LOG="$BUILD/fuzz-$TARGET.log"
echo "fuzz: running fuzz_$TARGET for ${SECONDS_TO_RUN}s (seeds $SEEDS, new inputs $WORK, log $LOG)"

# libFuzzer writes new inputs into the first corpus folder only: the work copy, never the seeds.
# Leaks are errors (detect_leaks); UBSan reports abort (built with -fno-sanitize-recover).
set +e
ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=0}" \
UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}" \
  "$BUILD/fuzz_$TARGET" "$WORK" "$SEEDS" \
  -max_total_time="$SECONDS_TO_RUN" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  -artifact_prefix="$ARTIFACTS" ${FUZZ_ARGS:-} 2>&1 | tee "$LOG" | grep -v -E '^#[0-9]+[[:space:]]+(NEW|REDUCE|pulse)'
rc=${PIPESTATUS[0]}
set -e

# The last status line carries cov/ft/exec/s; the final stats carry the totals.
last=$(grep -E '^#[0-9]+' "$LOG" | tail -1 || true)
execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$LOG" | tail -1)
rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$LOG" | tail -1)
cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$last")
ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$last")
corpus=$(sed -n 's/.* corp: \([0-9]*\/[0-9a-zA-Z]*\).*/\1/p' <<<"$last")
echo "fuzz: $TARGET: ${execs:-?} executions, ${rate:-?} exec/s, cov: ${cov:-?}, ft: ${ft:-?}, corpus ${corpus:-?}, exit $rc"
if [ "$rc" -ne 0 ]; then
  echo "fuzz: $TARGET FAILED (exit $rc); reproducer(s) in $ARTIFACTS:" >&2
  ls -1 "$ARTIFACTS" >&2 || true
fi
exit "$rc"
