#!/usr/bin/env bash
# The split-ratio sweep: RGI-NNet against GI-NNet RGB and RGB-D at several labelled fractions.
#
#   scripts/sweep_splits.sh CONFIG OUT [--fractions 0.1,0.3,0.5,0.7,0.9] [--seeds N]
#       [--methods rginnet,ginnet_rgb,ginnet_rgbd] [--jobs J] [--sshloginfile FILE] [--slurm]
#       [--vqvae-config FILE] [-- grasp train options]
#
# CONFIG is a grasp config (configs/rginnet_cornell.yaml): its data.root and data.split (the fixed
# test split), schedule and loss serve every cell. First the VQ-VAE (--vqvae-config, default
# configs/vqvae_cornell.yaml) is pretrained once on the unlabelled training side of that split
# (OUT/vqvae). Then every (fraction F, method, seed S) cell trains in OUT/cells/fF_METHOD_sS with
# data.labels=train:F:S (the same labelled images for every method, nested across fractions) and
# train.seed=S, the same number of optimizer steps at every fraction (the config's epochs x
# steps_per_epoch) and no model selection (the last epoch), and is evaluated once on the test split.
# Resumable: a cell with test_eval.json is skipped, one with checkpoints/last.safetensors resumed.
# Cells are independent processes, one thread each, one at a time by default. --jobs J hands them
# to GNU parallel, J at a time on this machine; --sshloginfile FILE (GNU parallel's host list: one
# ssh login a line, ':' is this machine) runs J at a time on each host. Every host must have GNU
# parallel and see this repository, the data and OUT at the same absolute paths (relative paths are
# taken from the repository root); OUT/parallel_joblog.tsv records where each cell ran. --slurm
# trains nothing: it prints a Slurm job-array script (task i trains cell i) and how to submit it.
# Every route trains a cell with the same command, the one-cell entry point of this script:
#   scripts/sweep_splits.sh CONFIG OUT --vqvae-config FILE --cell NAME [-- grasp train options]
# (NAME: vqvae, or fF_METHOD_sS). Then `grasp sweep-report OUT` writes OUT/sweep.{md,csv,png}.
# GRASP (default build/grasp) picks the binary; VQ_THREADS (default J) the VQ-VAE's threads.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 2; }
[[ $# -lt 2 ]] && usage
GRASP=${GRASP:-build/grasp}
config=$1 out=$2
shift 2
fractions=0.1,0.3,0.5,0.7,0.9 seeds=1 methods=rginnet,ginnet_rgb,ginnet_rgbd jobs=1 vq_config=configs/vqvae_cornell.yaml
hosts= slurm=0 cell=
while [[ $# -gt 0 && $1 != -- ]]; do
  case $1 in
    --fractions) fractions=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --vqvae-config) vq_config=$2; shift 2 ;;
    --sshloginfile) hosts=$2; shift 2 ;;
    --slurm) slurm=1; shift ;;
    --cell) cell=$2; shift 2 ;;
    *) echo "sweep_splits: unknown option '$1'" >&2; usage ;;
  esac
done
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
[[ -x $GRASP ]] || { echo "sweep_splits: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
[[ -f $config ]] || { echo "sweep_splits: config $config not found" >&2; exit 1; }
[[ -f $vq_config ]] || { echo "sweep_splits: VQ-VAE config $vq_config not found" >&2; exit 1; }
[[ $seeds =~ ^[1-9][0-9]*$ ]] || { echo "sweep_splits: --seeds expects a positive count, got '$seeds'" >&2; exit 1; }
[[ $jobs =~ ^[1-9][0-9]*$ ]] || { echo "sweep_splits: --jobs expects a positive count, got '$jobs'" >&2; exit 1; }
[[ -z $hosts || -f $hosts ]] || { echo "sweep_splits: sshloginfile $hosts not found" >&2; exit 1; }
((slurm)) && [[ -n $hosts ]] && { echo "sweep_splits: --slurm and --sshloginfile exclude each other" >&2; exit 1; }
IFS=, read -r -a fraction_list <<< "$fractions"
IFS=, read -r -a method_list <<< "$methods"
for m in "${method_list[@]}"; do
  case $m in rginnet|ginnet_rgb|ginnet_rgbd) ;; *) echo "sweep_splits: unknown method '$m' (known: rginnet, ginnet_rgb, ginnet_rgbd)" >&2; exit 1 ;; esac
done
# The resolved grasp config (--set options applied) names the data and the test split (checked
# once up front; a one-cell run needs it for the VQ-VAE only).
if [[ -z $cell || $cell == vqvae ]]; then
  resolved=$("$GRASP" train "$config" --print-config "${extra[@]}" --set model.vqvae_checkpoint=set-per-cell)
  value() { awk -v s="$1" -v k="$2" '/^[^ ]/ { sec = $1 } sec == s":" && $1 == k":" { print $2; exit }' <<< "$resolved"; }
  root=$(value data root) split=$(value data split) dataset=$(value data dataset)
fi
mkdir -p "$out/cells"
vq=$out/vqvae

# One run directory: train (or resume, or skip), with its log beside it.
run_cell() {
  local dir=$1; shift
  if [[ -f $dir/test_eval.json ]]; then echo "sweep_splits: $(basename "$dir") already done"; return 0; fi
  mkdir -p "$dir"
  if [[ -f $dir/checkpoints/last.safetensors ]]; then
    echo "sweep_splits: resuming $(basename "$dir")"
    "$GRASP" train --resume "$dir" --quiet >> "$dir/stdout.log" 2>&1
  else
    echo "sweep_splits: $(basename "$dir")"
    "$GRASP" train "$@" --out "$dir" --quiet > "$dir/stdout.log" 2>&1
  fi || { echo "sweep_splits: $(basename "$dir") failed (see $dir/stdout.log)" >&2; return 1; }
}

# One cell by its name: the VQ-VAE (once for this test split; its unlabelled images are the training
# side) or fF_METHOD_sS. Every route (serial, --jobs, --sshloginfile, --slurm) comes down to this.
train_named() {
  local name=$1 f m s
  local -a arch
  if [[ $name == vqvae ]]; then
    run_cell "$vq" "$vq_config" --set "data.root=$root" --set "data.split=$split" --set "data.dataset=$dataset" \
      --set train.threads="${VQ_THREADS:-$jobs}"
    return
  fi
  [[ $name =~ ^f([^_]+)_(rginnet|ginnet_rgb|ginnet_rgbd)_s([1-9][0-9]*)$ ]] ||
    { echo "sweep_splits: unknown cell '$name' (vqvae or fF_METHOD_sS, e.g. f0.1_rginnet_s1)" >&2; return 1; }
  f=${BASH_REMATCH[1]} m=${BASH_REMATCH[2]} s=${BASH_REMATCH[3]}
  case $m in
    rginnet) arch=(--set model.arch=rginnet --set model.input_channels=3 --set "model.vqvae_checkpoint=$vq/checkpoints/best.safetensors") ;;
    ginnet_rgb) arch=(--set model.arch=ginnet --set model.input_channels=3) ;;
    ginnet_rgbd) arch=(--set model.arch=ginnet --set model.input_channels=4) ;;
  esac
  run_cell "$out/cells/$name" "$config" "${extra[@]}" "${arch[@]}" --set "data.labels=train:$f:$s" \
    --set "train.seed=$s" --set data.val_fraction=0 --set train.early_stopping_patience=0 --set train.threads=1
}

# The one-cell entry point (what GNU parallel and the Slurm tasks run).
if [[ -n $cell ]]; then
  train_named "$cell"
  exit
fi

need_vq=0
for m in "${method_list[@]}"; do [[ $m == rginnet ]] && need_vq=1; done
cells=()
for f in "${fraction_list[@]}"; do
  for s in $(seq 1 "$seeds"); do
    for m in "${method_list[@]}"; do cells+=("f${f}_${m}_s$s"); done
  done
done
# The one-cell command as a shell line, run from the repository's absolute path (the same on every
# host): "$cell_cmd NAME$extra_q". env: also for hosts whose login shell is not a Bourne shell.
printf -v cd_repo 'cd %q && env' "$PWD"
printf -v one_cell 'GRASP=%q bash scripts/sweep_splits.sh %q %q --vqvae-config %q --cell' "$GRASP" "$config" "$out" "$vq_config"
cell_cmd="$cd_repo $one_cell"
extra_q=
((${#extra[@]})) && extra_q=" --$(printf ' %q' "${extra[@]}")"

if ((slurm)); then
  # A job-array script on stdout; nothing is trained or submitted.
  squote() { printf "'%s'" "${1//\'/\'\\\'\'}"; }
  vq_threads=${VQ_THREADS:-$jobs}
  abs_out=$(cd "$out" && pwd)
  report_cmd=$(printf 'cd %q && %q sweep-report %q' "$PWD" "$GRASP" "$out")
  cat << EOF
#!/usr/bin/env bash
# Slurm job array: the ${#cells[@]} cells of scripts/sweep_splits.sh $config $out (printed by --slurm).
# Task i trains cell i with the one-cell command every route runs (resumable: a finished cell is
# skipped, so resubmitting the array trains only what is left). Every node must see $PWD,
# the data and $abs_out at these paths. Save this script as FILE, then submit from a login node:
EOF
  dep=
  if ((need_vq)); then
    echo "#   vq=\$(sbatch --parsable --job-name=sweep_vqvae --cpus-per-task=$vq_threads --output=$abs_out/slurm_vqvae_%j.out --wrap $(squote "$cd_repo VQ_THREADS=$vq_threads $one_cell vqvae$extra_q"))"
    dep=" --dependency=afterok:\$vq"
  fi
  cat << EOF
#   cells=\$(sbatch --parsable$dep FILE)
#   sbatch --dependency=afterok:\$cells --job-name=sweep_report --output=$abs_out/slurm_report_%j.out --wrap $(squote "$report_cmd")
# (the last one writes $out/sweep.{md,csv,png} once every cell has finished).
#SBATCH --job-name=sweep_splits
#SBATCH --array=0-$((${#cells[@]} - 1))
#SBATCH --cpus-per-task=1
#SBATCH --output=$abs_out/slurm_%A_%a.out
set -euo pipefail
cells=(${cells[*]})
$cell_cmd "\${cells[\$SLURM_ARRAY_TASK_ID]}"$extra_q
EOF
  exit 0
fi

# 1. The VQ-VAE, here and before any cell (every RGI-NNet cell reads it).
failed=0
if ((need_vq)); then train_named vqvae || exit 1; fi

# 2. The cells: one after the other, or through GNU parallel (J at a time, here or on each host).
if [[ $jobs == 1 && -z $hosts ]]; then
  for c in "${cells[@]}"; do train_named "$c" || failed=1; done
else
  command -v parallel > /dev/null ||
    { echo "sweep_splits: --jobs/--sshloginfile need GNU parallel (apt-get install parallel, or scripts/setup.sh)" >&2; exit 1; }
  popts=(--will-cite --halt never --line-buffer --jobs "$jobs" --joblog "$out/parallel_joblog.tsv")
  [[ -n $hosts ]] && popts+=(--sshloginfile "$hosts")
  parallel "${popts[@]}" "$cell_cmd {}$extra_q" ::: "${cells[@]}" || failed=1
fi

"$GRASP" sweep-report "$out"
exit $failed
