#!/usr/bin/env bash
# The main job on an embedded default: make a small synthetic Cornell-layout dataset, train a
# small GI-NNet on it for a few minutes, print the accuracy table, then predict a grasp on one
# image and write its picture. With CORNELL_DIR=/path/to/cornell it trains on real Cornell data.
set -euo pipefail
cd "$(dirname "$0")/.."
"$(dirname "$0")/setup.sh" >/dev/null
GRASP=./build/grasp
OUT="${DEMO_OUT:-runs/demo}"
mkdir -p "$OUT"

if [ -n "${CORNELL_DIR:-}" ]; then
  DATA="$CORNELL_DIR"
  SETS=(--set "data.root=$DATA" --set data.dataset=cornell)
else
  DATA="$OUT/data"
  N=200
  if [ "$(ls "$DATA"/01/pcd*cpos.txt 2>/dev/null | wc -l)" != "$N" ]; then
    echo "demo: generating $N synthetic RGB-D scenes in $DATA"
    rm -rf "$DATA/01" "$OUT/run"
    $GRASP synth --out "$DATA" --n "$N" --seed 1
  fi
  SETS=(--set "data.root=$DATA")
fi

RUN="$OUT/run"
if [ -f "$RUN/checkpoints/last.safetensors" ] && [ ! -f "$RUN/test_eval.md" ]; then
  echo "demo: resuming the interrupted run in $RUN"
  $GRASP train --resume "$RUN"
elif [ ! -f "$RUN/test_eval.md" ]; then
  echo "demo: training GI-NNet (channel size 16) on $DATA -> $RUN"
  $GRASP train configs/demo_synthetic.yaml "${SETS[@]}" --out "$RUN"
fi

echo
echo "demo: accuracy of the best checkpoint on the held-out test split"
$GRASP eval --checkpoint "$RUN/checkpoints/best.safetensors" --data "$DATA" --split seq:0.8

# One held-out image: the last one of the sorted ids.
LAST=$(ls "$DATA"/*/pcd*cpos.txt | sort | tail -n 1)
STEM="${LAST%cpos.txt}"
echo
echo "demo: predicting a grasp on $(basename "$STEM")"
$GRASP predict --checkpoint "$RUN/checkpoints/best.safetensors" --rgb "${STEM}r.png" --depth "${STEM}d.tiff" \
  --vis "$OUT/predict.png" --json "$OUT/predict.json"
echo "demo: wrote $OUT/predict.png, $OUT/predict.json, $RUN/curves.png"
