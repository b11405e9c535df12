#!/usr/bin/env bash
# Trains the committed few-label models on all 75 shared Cornell images, resumable:
#   models/few_labels/METHOD_fF_sS.safetensors  METHOD rginnet (on models/vqvae_cornell75.safetensors),
#       ginnet_rgb or ginnet_rgbd at labelled fraction F with label seed S (the labelled ids of
#       data.labels=train:F:S, the same for every method of a seed)
#   models/METHOD_cornell75_fF.safetensors       the first four (seed 1, rginnet and ginnet_rgb, F 0.1, 0.5)
# each with its config, metrics, curves, labelled ids and evaluation on all 75 images beside it.
# Usage: scripts/train_few_label_models.sh [RUNS (default runs/models)] [NAME ...]
#   NAME: METHOD_fF_sS (models/few_labels/) or METHOD_fF (seed 1, models/); default: the nine
#   {rginnet,ginnet_rgb,ginnet_rgbd}_f0.1_s{1,2,3}. GRASP picks the binary (build/grasp).
# A model already exported is skipped; a run with a checkpoint resumes. One thread per run: start two
# invocations with different NAMEs to use two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
GRASP=${GRASP:-build/grasp}
runs=${1:-runs/models}
shift || true
names=("$@")
if ((${#names[@]} == 0)); then
  for s in 1 2 3; do names+=(rginnet_f0.1_s$s ginnet_rgb_f0.1_s$s ginnet_rgbd_f0.1_s$s); done
fi
config=configs/rginnet_cornell.yaml
vqvae=models/vqvae_cornell75.safetensors

for name in "${names[@]}"; do
  [[ $name =~ ^(rginnet|ginnet_rgb|ginnet_rgbd)_f(0\.[0-9]+|1)(_s([1-9][0-9]*))?$ ]] ||
    { echo "train_few_label_models: unknown model '$name' (METHOD_fF_sS or METHOD_fF; METHOD rginnet, ginnet_rgb or ginnet_rgbd)" >&2; exit 2; }
  method=${BASH_REMATCH[1]} f=${BASH_REMATCH[2]} seed=${BASH_REMATCH[4]:-1}
  if [[ -n ${BASH_REMATCH[3]} ]]; then
    mkdir -p models/few_labels
    model=models/few_labels/$name
  else
    model=models/${method}_cornell75_f$f
  fi
  dir=$runs/$(basename "$model")
  if [[ -f $model.safetensors ]]; then echo "train_few_label_models: $model.safetensors already there"; continue; fi
  case $method in
    rginnet) arch=(--set model.arch=rginnet --set model.input_channels=3 --set "model.vqvae_checkpoint=$vqvae") ;;
    ginnet_rgb) arch=(--set model.arch=ginnet --set model.input_channels=3) ;;
    ginnet_rgbd) arch=(--set model.arch=ginnet --set model.input_channels=4) ;;
  esac
  mkdir -p "$dir"
  if [[ -f $dir/checkpoints/last.safetensors ]]; then
    echo "train_few_label_models: resuming $dir"
    "$GRASP" train --resume "$dir" --quiet >> "$dir/stdout.log" 2>&1
  else
    echo "train_few_label_models: $dir"
    # Every shared image in training (no test split), labels at fraction f with the seed, no
    # validation: the last epoch of the fixed schedule is the model (the sweep's protocol).
    "$GRASP" train "$config" "${arch[@]}" --set data.split=all --set "data.labels=train:$f:$seed" \
      --set data.val_fraction=0 --set train.early_stopping_patience=0 --set "train.seed=$seed" --set train.threads=1 \
      --out "$dir" --quiet > "$dir/stdout.log" 2>&1
  fi || { echo "train_few_label_models: $dir failed (see $dir/stdout.log)" >&2; exit 1; }
  # best.safetensors: without validation the trainer selects the last epoch (as in the sweep's cells)
  "$GRASP" export --checkpoint "$dir/checkpoints/best.safetensors" --weights "$model.safetensors.tmp"
  # Its paths rewritten for models/ (a run's config.yaml names them relative to the run folder).
  "$GRASP" train "$dir/config.yaml" --print-config-for "$(dirname "$model")" > "${model}_config.yaml"
  cp "$dir/metrics.csv" "${model}_metrics.csv"
  cp "$dir/curves.png" "${model}_curves.png"
  cp "$dir/split.txt" "${model}_split.txt"
  cp "$dir/test_eval.json" "${model}_eval_all.json"  # all 75 images, its labelled ones among them
  mv "$model.safetensors.tmp" "$model.safetensors"
  echo "train_few_label_models: wrote $model.safetensors"
done
