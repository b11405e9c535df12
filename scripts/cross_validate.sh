#!/usr/bin/env bash
# K-fold cross-validation with `grasp train`: one resumable run per fold, then mean ± std of the
# per-fold test accuracy (each fold's best-on-validation checkpoint on its held-out images).
#
#   scripts/cross_validate.sh CONFIG OUT_DIR [FOLDS [FIRST_FOLD [LAST_FOLD]]] [--jobs J]
#       [--sshloginfile FILE] [--slurm] [-- --set key=value ...]
#
# Fold K uses data.split=fold:K/FOLDS:SPLIT_SEED (SPLIT_SEED=1 by default: folds cut from a seeded
# shuffle of the image ids). A fold whose run directory has test_eval.json is skipped; one with a
# checkpoints/last.safetensors is resumed, so the script can be stopped (Ctrl-C) and run again.
# Folds run one after the other by default. --jobs J hands them to GNU parallel, J at a time on
# this machine (each output line prefixed with its fold); --sshloginfile FILE (GNU parallel's host
# list: one ssh login a line, ':' is this machine) runs J at a time on each host. Every host must
# have GNU parallel and see this repository, the data and OUT_DIR at the same absolute paths
# (relative paths are taken from the repository root); OUT_DIR/parallel_joblog.tsv records where
# each fold ran. --slurm trains nothing: it prints a Slurm job-array script (task i trains fold
# FIRST_FOLD+i) and how to submit it. Every route trains a fold with the same command,
#   scripts/cross_validate.sh CONFIG OUT_DIR FOLDS --fold K [-- --set key=value ...]
# Writes OUT_DIR/cv_summary.md with `grasp cv-report` (per fold: accuracy, the tested epoch, epochs run
# and the wall minutes of its training steps from metrics.csv, validation excluded; the mean +- std over
# folds and the pooled accuracy with its Wilson 95 % interval). GRASP (default build/grasp) picks the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/grid.sh
GRID_TAG=cross_validate
if [[ $# -lt 2 ]]; then
  awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"
  exit 2
fi
GRASP=${GRASP:-build/grasp}
SPLIT_SEED=${SPLIT_SEED:-1}
config=$1 out=$2
shift 2
folds=5 first=1 last= jobs=1 hosts= slurm=0 fold= positional=0
# FOLDS FIRST LAST, and this script's options, until `--`; anything else after the three numbers
# goes to grasp train, as it always did.
while [[ $# -gt 0 && $1 != -- ]]; do
  case $1 in
    --jobs) jobs=$2; shift 2 ;;
    --sshloginfile) hosts=$2; shift 2 ;;
    --slurm) slurm=1; shift ;;
    --fold) fold=$2; shift 2 ;;
    *)
      ((positional < 3)) || break
      case $positional in 0) folds=$1 ;; 1) first=$1 ;; 2) last=$1 ;; esac
      positional=$((positional + 1)); shift ;;
  esac
done
last=${last:-$folds}
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
[[ -x $GRASP ]] || { echo "cross_validate: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
[[ -f $config ]] || { echo "cross_validate: config $config not found" >&2; exit 1; }
for v in folds first last jobs; do
  [[ ${!v} =~ ^[1-9][0-9]*$ ]] || { echo "cross_validate: $v expects a positive count, got '${!v}'" >&2; exit 1; }
done
((first <= last && last <= folds)) || { echo "cross_validate: folds $first..$last are not within 1..$folds" >&2; exit 1; }
[[ -z $fold || ($fold =~ ^[1-9][0-9]*$ && $fold -le $folds) ]] ||
  { echo "cross_validate: --fold expects a fold in 1..$folds, got '$fold'" >&2; exit 1; }
[[ -z $hosts || -f $hosts ]] || { echo "cross_validate: sshloginfile $hosts not found" >&2; exit 1; }
((slurm)) && [[ -n $hosts ]] && { echo "cross_validate: --slurm and --sshloginfile exclude each other" >&2; exit 1; }
mkdir -p "$out"

# One fold: train (or resume, or skip). Every route (serial, --jobs, --sshloginfile, --slurm) comes down to this.
run_fold() {
  local k=$1 run=$out/fold$1
  if [[ -f $run/test_eval.json ]]; then
    echo "cross_validate: fold $k/$folds already done ($run)"
  elif [[ -f $run/checkpoints/last.safetensors ]]; then
    echo "cross_validate: resuming fold $k/$folds ($run)"
    "$GRASP" train --resume "$run"
  else
    echo "cross_validate: fold $k/$folds -> $run"
    "$GRASP" train "$config" --out "$run" --set "data.split=fold:$k/$folds:$SPLIT_SEED" "${extra[@]}"
  fi
}

# The one-fold entry point (what GNU parallel and the Slurm tasks run).
if [[ -n $fold ]]; then
  run_fold "$fold"
  exit
fi

# The one-fold command as a shell line, run from the repository's absolute path (the same on every
# host): "$fold_cmd K$extra_q". env: also for hosts whose login shell is not a Bourne shell.
printf -v fold_cmd 'cd %q && env GRASP=%q SPLIT_SEED=%q bash scripts/cross_validate.sh %q %q %q --fold' \
  "$PWD" "$GRASP" "$SPLIT_SEED" "$config" "$out" "$folds"
extra_q=
((${#extra[@]})) && extra_q=" --$(printf ' %q' "${extra[@]}")"

if ((slurm)); then
  # A job-array script on stdout; nothing is trained or submitted.
  threads=$("$GRASP" train "$config" --print-config "${extra[@]}" |
    awk '/^[^ ]/ { sec = $1 } sec == "train:" && $1 == "threads:" { print $2; exit }')
  abs_out=$(cd "$out" && pwd)
  fold_list=$(seq -s ' ' "$first" "$last")
  printf -v summary_cmd 'cd %q && env GRASP=%q SPLIT_SEED=%q bash scripts/cross_validate.sh %q %q %q %q %q' \
    "$PWD" "$GRASP" "$SPLIT_SEED" "$config" "$out" "$folds" "$first" "$last"
  cat << EOF
#!/usr/bin/env bash
# Slurm job array: folds $first..$last of $folds, scripts/cross_validate.sh $config $out (printed by --slurm).
# Task i trains fold $first+i with the one-fold command every route runs (resumable: a finished fold is
# skipped, so resubmitting the array trains only what is left). Every node must see $PWD,
# the data and $abs_out at these paths. Save this script as FILE, then submit from a login node:
#   folds=\$(sbatch --parsable FILE)
#   sbatch --dependency=afterok:\$folds --job-name=cv_summary --output=$abs_out/slurm_summary_%j.out --wrap $(grid_squote "$summary_cmd$extra_q")
# (the last one skips every finished fold and writes $out/cv_summary.md).
EOF
  if [[ ${threads:-0} == 0 ]]; then
    echo "# train.threads is 0 (all of a node's cores): give it a count (-- --set train.threads=T) to match --cpus-per-task."
    threads=1
  fi
  cat << EOF
#SBATCH --job-name=cross_validate
#SBATCH --array=0-$((last - first))
#SBATCH --cpus-per-task=$threads
#SBATCH --output=$abs_out/slurm_%A_%a.out
set -euo pipefail
folds=($fold_list)
$fold_cmd "\${folds[\$SLURM_ARRAY_TASK_ID]}"$extra_q
EOF
  exit 0
fi

failed=0
if [[ $jobs == 1 && -z $hosts ]]; then
  for k in $(seq "$first" "$last"); do run_fold "$k"; done  # serially: stops at the first failing fold
else
  GRID_TAGSTRING='fold {}:' grid_dispatch "$jobs" "$hosts" "$out/parallel_joblog.tsv" "$fold_cmd {}$extra_q" \
    $(seq "$first" "$last") || failed=1
fi

# Summary over the folds that finished, from their test_eval.json and metrics.csv (grasp cv-report).
"$GRASP" cv-report "$out" --folds "$folds" --config "$config" --split-seed "$SPLIT_SEED" --options "${extra[*]}" 2> /dev/null
exit $failed
