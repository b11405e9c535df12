#!/usr/bin/env bash
# Trains the committed few-label models on all 75 shared Cornell images (issue 17), resumable:
#   models/rginnet_cornell75_f0.{1,5}.safetensors    RGI-NNet on models/vqvae_cornell75.safetensors
#   models/ginnet_rgb_cornell75_f0.{1,5}.safetensors GI-NNet RGB, the same labelled images
# each with its config, metrics, curves, labelled ids and evaluation on all 75 images beside it.
# Usage: scripts/train_few_label_models.sh [RUNS (default runs/models)] [NAME ...]
#   NAME: rginnet_f0.1, ginnet_rgb_f0.5, ... (default: all four). GRASP picks the binary (build/grasp).
# A model already exported is skipped; a run with a checkpoint resumes. One thread per run: start two
# invocations with different NAMEs to use two cores.
set -euo pipefail
cd "$(dirname "$0")/.."
GRASP=${GRASP:-build/grasp}
runs=${1:-runs/models}
shift || true
names=("$@")
((${#names[@]})) || names=(rginnet_f0.1 ginnet_rgb_f0.1 rginnet_f0.5 ginnet_rgb_f0.5)
config=configs/rginnet_cornell.yaml
vqvae=models/vqvae_cornell75.safetensors

for name in "${names[@]}"; do
  [[ $name =~ ^(rginnet|ginnet_rgb)_f(0\.[0-9]+|1)$ ]] ||
    { echo "train_few_label_models: unknown model '$name' (rginnet_fF or ginnet_rgb_fF)" >&2; exit 2; }
  method=${BASH_REMATCH[1]} f=${BASH_REMATCH[2]}
  model=models/${method}_cornell75_f$f
  dir=$runs/${method}_cornell75_f$f
  if [[ -f $model.safetensors ]]; then echo "train_few_label_models: $model.safetensors already there"; continue; fi
  case $method in
    rginnet) arch=(--set model.arch=rginnet --set model.input_channels=3 --set "model.vqvae_checkpoint=$vqvae") ;;
    ginnet_rgb) arch=(--set model.arch=ginnet --set model.input_channels=3) ;;
  esac
  mkdir -p "$dir"
  if [[ -f $dir/checkpoints/last.safetensors ]]; then
    echo "train_few_label_models: resuming $dir"
    "$GRASP" train --resume "$dir" --quiet >> "$dir/stdout.log" 2>&1
  else
    echo "train_few_label_models: $dir"
    # Every shared image in training (no test split), labels at fraction f with seed 1, no validation:
    # the last epoch of the fixed schedule is the model (the sweep's protocol).
    "$GRASP" train "$config" "${arch[@]}" --set data.split=all --set "data.labels=train:$f:1" \
      --set data.val_fraction=0 --set train.early_stopping_patience=0 --set train.seed=1 --set train.threads=1 \
      --out "$dir" --quiet > "$dir/stdout.log" 2>&1
  fi || { echo "train_few_label_models: $dir failed (see $dir/stdout.log)" >&2; exit 1; }
  # best.safetensors: without validation the trainer selects the last epoch (as in the sweep's cells)
  "$GRASP" export --checkpoint "$dir/checkpoints/best.safetensors" --weights "$model.safetensors.tmp"
  cp "$dir/config.yaml" "${model}_config.yaml"
  cp "$dir/metrics.csv" "${model}_metrics.csv"
  cp "$dir/curves.png" "${model}_curves.png"
  cp "$dir/split.txt" "${model}_split.txt"
  cp "$dir/test_eval.json" "${model}_eval_all.json"  # all 75 images, its labelled ones among them
  mv "$model.safetensors.tmp" "$model.safetensors"
  echo "train_few_label_models: wrote $model.safetensors"
done
