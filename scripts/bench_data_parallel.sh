#!/usr/bin/env bash
# Data-parallel training speed on this machine: GI-NNet training images/s for one process with P
# threads and for P ranks (mpirun) with one thread each, per-rank and synchronised batch norm, and
# the time the ranks spend in collectives (the gradient allreduce, mostly) per step and its share.
#
#   scripts/bench_data_parallel.sh [STEPS [RANKS]] [-- grasp train options]
#
# Trains configs/ginnet_cornell75.yaml (224 px, batches of 8, RGB-D) on the shared Cornell images
# (GRASP_SHARED_DIR, default ../shared) for 2 epochs of STEPS steps (default 10), with no validation
# and no test split, and reports the second epoch from metrics.csv (the first one warms up).
# Writes runs/bench_data_parallel/ (the runs and their logs). GRASP (default build/grasp) picks the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
GRASP=${GRASP:-build/grasp}
steps=10 ranks=2
[[ $# -gt 0 && $1 != -- ]] && { steps=$1; shift; }
[[ $# -gt 0 && $1 != -- ]] && { ranks=$1; shift; }
[[ $# -gt 0 && $1 == -- ]] && shift
[[ $steps =~ ^[1-9][0-9]*$ && $ranks =~ ^[1-9][0-9]*$ ]] || { echo "bench_data_parallel: STEPS and RANKS are positive counts" >&2; exit 2; }
[[ -x $GRASP ]] || { echo "bench_data_parallel: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
command -v mpirun > /dev/null || { echo "bench_data_parallel: mpirun not found (scripts/setup.sh installs openmpi-bin)" >&2; exit 1; }
out=runs/bench_data_parallel
rm -rf "$out"
mkdir -p "$out"
common=(configs/ginnet_cornell75.yaml --quiet --set "data.root=${GRASP_SHARED_DIR:-../shared}/data/cornell"
        --set data.split=all --set data.val_fraction=0 --set train.epochs=2 --set "train.steps_per_epoch=$steps"
        --set schedule.name=constant "$@")
mpi=(mpirun --oversubscribe --quiet -np "$ranks")
[[ $(id -u) == 0 ]] && mpi+=(--allow-run-as-root)

# The second epoch's value of metrics.csv column $2 in run $1 ("" when absent).
col() { awk -F, -v c="$2" 'NR == 1 { for (i = 1; i <= NF; i++) if ($i == c) k = i } NR == 3 && k { print $k }' "$1/metrics.csv"; }
row() {
  local name=$1 dir=$2 ips sec ar
  ips=$(col "$dir" images_per_s) sec=$(col "$dir" seconds) ar=$(col "$dir" allreduce_s)
  awk -v n="$name" -v ips="$ips" -v sec="$sec" -v ar="${ar:-0}" -v steps="$steps" 'BEGIN {
    ms = "-"; share = "-"
    if (ar > 0) { ms = sprintf("%.1f", 1000 * ar / steps); share = sprintf("%.1f %%", 100 * ar / sec) }
    printf "| %s | %.2f | %.3f | %s | %s |\n", n, ips, sec / steps, ms, share }'
}

"$GRASP" train "${common[@]}" --set "train.threads=$ranks" --out "$out/one" > "$out/one.log" 2>&1
"${mpi[@]}" "$GRASP" train "${common[@]}" --set train.threads=1 --out "$out/ranks" > "$out/ranks.log" 2>&1
"${mpi[@]}" "$GRASP" train "${common[@]}" --set train.threads=1 --set train.sync_batchnorm=true --out "$out/ranks_sync" > "$out/ranks_sync.log" 2>&1

echo "GI-NNet training, global batch 8 at 224 px, epoch 2 of 2 x $steps steps ($(nproc) cores, $(date -u +%F))"
echo
echo "| configuration | images/s | s/step | collectives ms/step | share of the step |"
echo "|---|---:|---:|---:|---:|"
row "1 process x $ranks threads" "$out/one"
row "$ranks ranks x 1 thread, per-rank batch norm" "$out/ranks"
row "$ranks ranks x 1 thread, synchronised batch norm" "$out/ranks_sync"
