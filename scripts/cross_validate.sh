#!/usr/bin/env bash
# K-fold cross-validation with `grasp train`: one resumable run per fold, then mean ± std of the
# per-fold test accuracy (each fold's best-on-validation checkpoint on its held-out images).
#
#   scripts/cross_validate.sh CONFIG OUT_DIR [FOLDS [FIRST_FOLD [LAST_FOLD]]] [-- --set key=value ...]
#
# Fold K uses data.split=fold:K/FOLDS:SPLIT_SEED (SPLIT_SEED=1 by default: folds cut from a seeded
# shuffle of the image ids). A fold whose run directory has test_eval.json is skipped; one with a
# checkpoints/last.safetensors is resumed, so the script can be stopped (Ctrl-C) and run again.
# Writes OUT_DIR/cv_summary.md (per fold: accuracy, best epoch, epochs run, and the wall minutes of
# its training steps from metrics.csv, validation excluded). GRASP (default build/grasp) picks the binary.
set -euo pipefail
cd "$(dirname "$0")/.."
if [[ $# -lt 2 ]]; then
  sed -n '2,11p' "$0" | sed 's/^# \{0,1\}//'
  exit 2
fi
GRASP=${GRASP:-build/grasp}
SPLIT_SEED=${SPLIT_SEED:-1}
config=$1 out=$2
shift 2
folds=5 first=1 last=
for var in folds first last; do
  if [[ $# -gt 0 && $1 != -- ]]; then printf -v "$var" '%s' "$1"; shift; fi
done
last=${last:-$folds}
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
[[ -x $GRASP ]] || { echo "cross_validate: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
[[ -f $config ]] || { echo "cross_validate: config $config not found" >&2; exit 1; }
mkdir -p "$out"

for k in $(seq "$first" "$last"); do
  run=$out/fold$k
  if [[ -f $run/test_eval.json ]]; then
    echo "cross_validate: fold $k/$folds already done ($run)"
  elif [[ -f $run/checkpoints/last.safetensors ]]; then
    echo "cross_validate: resuming fold $k/$folds ($run)"
    "$GRASP" train --resume "$run"
  else
    echo "cross_validate: fold $k/$folds -> $run"
    "$GRASP" train "$config" --out "$run" --set "data.split=fold:$k/$folds:$SPLIT_SEED" "${extra[@]}"
  fi
done

# Summary over the folds that finished (top-level "images"/"correct" of each test_eval.json).
{
  echo "# Cross-validation of $config ($folds folds, split seed $SPLIT_SEED)"
  echo
  # What was passed to `grasp train` beyond the fold's split (e.g. train.select_on=test).
  if [[ ${#extra[@]} -gt 0 ]]; then echo "grasp train options: ${extra[*]}"; echo; fi
  echo "| fold | test images | correct | accuracy | best epoch | epochs run | training min |"
  echo "|---:|---:|---:|---:|---:|---:|---:|"
  for k in $(seq 1 "$folds"); do
    run=$out/fold$k j=$out/fold$k/test_eval.json
    [[ -f $j ]] || continue
    n=$(grep -m1 '^  "images"' "$j" | tr -dc 0-9)
    c=$(grep -m1 '^  "correct"' "$j" | tr -dc 0-9)
    best=$(grep -E '^epoch [0-9]+: .* best$' "$run/train.log" | tail -n 1 | sed -E 's/^epoch ([0-9]+):.*/\1/')
    # metrics.csv: the last row's epoch, and the sum of the per-epoch seconds (the last column)
    read -r epochs minutes < <(awk -F, 'NR > 1 { e = $1; s += $NF } END { printf "%d %.1f\n", e, s / 60 }' "$run/metrics.csv")
    awk -v k="$k" -v n="$n" -v c="$c" -v b="${best:--}" -v e="$epochs" -v m="$minutes" \
      'BEGIN { printf "| %d | %d | %d | %.1f %% | %s | %d | %s |\n", k, n, c, 100 * c / n, b, e, m }'
    echo "$c $n" >> "$out/.cv_counts"
  done
  if [[ -f $out/.cv_counts ]]; then
    awk '{ a = 100 * $1 / $2; s += a; ss += a * a; m++; c += $1; n += $2 }
         END { mean = s / m; sd = m > 1 ? sqrt((ss - m * mean * mean) / (m - 1)) : 0;
               printf "\n%d of %d folds: mean %.1f %% +- %.1f %% (sample std over folds); pooled %d/%d = %.1f %%\n",
                      m, '"$folds"', mean, sd, c, n, 100 * c / n }' "$out/.cv_counts"
    rm -f "$out/.cv_counts"
  fi
} > "$out/cv_summary.md"
cat "$out/cv_summary.md"
