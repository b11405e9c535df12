#!/usr/bin/env bash
# The split-ratio sweep: RGI-NNet against GI-NNet RGB and RGB-D at several labelled fractions.
#
#   scripts/sweep_splits.sh CONFIG OUT [--fractions 0.1,0.3,0.5,0.7,0.9] [--seeds N]
#       [--methods rginnet,ginnet_rgb,ginnet_rgbd] [--jobs J] [--vqvae-config FILE] [-- grasp train options]
#
# CONFIG is a grasp config (configs/rginnet_cornell.yaml): its data.root and data.split (the fixed
# test split), schedule and loss serve every cell. First the VQ-VAE (--vqvae-config, default
# configs/vqvae_cornell.yaml) is pretrained once on the unlabelled training side of that split
# (OUT/vqvae). Then every (fraction F, method, seed S) cell trains in OUT/cells/fF_METHOD_sS with
# data.labels=train:F:S (the same labelled images for every method, nested across fractions) and
# train.seed=S, the same number of optimizer steps at every fraction (the config's epochs x
# steps_per_epoch) and no model selection (the last epoch), and is evaluated once on the test split.
# Resumable: a cell with test_eval.json is skipped, one with checkpoints/last.safetensors resumed.
# Cells are independent processes, J at a time, one thread each. Then `grasp sweep-report OUT`
# writes OUT/sweep.{md,csv,png}. GRASP (default build/grasp) picks the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
usage() { sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
[[ $# -lt 2 ]] && usage
GRASP=${GRASP:-build/grasp}
config=$1 out=$2
shift 2
fractions=0.1,0.3,0.5,0.7,0.9 seeds=1 methods=rginnet,ginnet_rgb,ginnet_rgbd jobs=1 vq_config=configs/vqvae_cornell.yaml
while [[ $# -gt 0 && $1 != -- ]]; do
  case $1 in
    --fractions) fractions=$2; shift 2 ;;
    --seeds) seeds=$2; shift 2 ;;
    --methods) methods=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --vqvae-config) vq_config=$2; shift 2 ;;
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
IFS=, read -r -a fraction_list <<< "$fractions"
IFS=, read -r -a method_list <<< "$methods"
for m in "${method_list[@]}"; do
  case $m in rginnet|ginnet_rgb|ginnet_rgbd) ;; *) echo "sweep_splits: unknown method '$m' (known: rginnet, ginnet_rgb, ginnet_rgbd)" >&2; exit 1 ;; esac
done
# The resolved grasp config (--set options applied) names the data and the test split.
resolved=$("$GRASP" train "$config" --print-config "${extra[@]}" --set model.vqvae_checkpoint=set-per-cell)
value() { awk -v s="$1" -v k="$2" '/^[^ ]/ { sec = $1 } sec == s":" && $1 == k":" { print $2; exit }' <<< "$resolved"; }
root=$(value data root) split=$(value data split) dataset=$(value data dataset)
mkdir -p "$out/cells"

# One cell: train (or resume, or skip), with its log beside it.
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

# 1. The VQ-VAE, once for this test split (its unlabelled images: the training side).
vq=$out/vqvae
need_vq=0
for m in "${method_list[@]}"; do [[ $m == rginnet ]] && need_vq=1; done
if ((need_vq)); then
  run_cell "$vq" "$vq_config" --set "data.root=$root" --set "data.split=$split" --set "data.dataset=$dataset" \
    --set train.threads="${VQ_THREADS:-$jobs}"
fi

# 2. The cells, J at a time.
failed=0
running=0
for f in "${fraction_list[@]}"; do
  for s in $(seq 1 "$seeds"); do
    for m in "${method_list[@]}"; do
      case $m in
        rginnet) arch=(--set model.arch=rginnet --set model.input_channels=3 --set "model.vqvae_checkpoint=$vq/checkpoints/best.safetensors") ;;
        ginnet_rgb) arch=(--set model.arch=ginnet --set model.input_channels=3) ;;
        ginnet_rgbd) arch=(--set model.arch=ginnet --set model.input_channels=4) ;;
      esac
      run_cell "$out/cells/f${f}_${m}_s$s" "$config" "${extra[@]}" "${arch[@]}" --set "data.labels=train:$f:$s" \
        --set "train.seed=$s" --set data.val_fraction=0 --set train.early_stopping_patience=0 --set train.threads=1 &
      running=$((running + 1))
      if ((running >= jobs)); then wait -n || failed=1; running=$((running - 1)); fi
    done
  done
done
while ((running > 0)); do wait -n || failed=1; running=$((running - 1)); done

"$GRASP" sweep-report "$out"
exit $failed
