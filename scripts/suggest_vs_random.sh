#!/usr/bin/env bash
# Does `grasp suggest` pick better images to label than chance? (issue 39) On one fold of a Cornell
# folder, start from a sweep cell's labelled images and its model, add N images chosen by
# `grasp suggest` (among the fold's unlabelled training images) or N at random (several draws),
# retrain each with the same few-label recipe, and report each run's test accuracy with its interval.
#
#   scripts/suggest_vs_random.sh SWEEP_CELL OUT [--n 6] [--draws 3] [--method ginnet_rgbd] [-- grasp train options]
#
# SWEEP_CELL: a finished cell of scripts/sweep_splits.sh (e.g. docs/results/cornell75_sweep/cells/
# k1_f0.1_ginnet_rgbd_s1): its config.yaml is the recipe (fold, schedule, loss; its data.labels is
# replaced), its split.txt the fold and the starting labels, its checkpoints/best.safetensors the
# model that ranks the candidates. OUT/pool holds the fold's training images (hard links) with the
# starting labels only, so suggest's candidates are exactly the unlabelled ones; OUT/runs/suggest and
# OUT/runs/random_rR train on the start + the N added images (ids files OUT/labels_*.txt).
# Resumable (grid runs); OUT/result.md is written at the end (grasp sweep-report's Wilson intervals).
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/grid.sh
GRID_TAG=suggest_vs_random
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 2; }
[[ $# -lt 2 ]] && usage
GRASP=${GRASP:-build/grasp}
cell=$1 out=$2
shift 2
n=6 draws=3
while [[ $# -gt 0 && $1 != -- ]]; do
  case $1 in
    --n) n=$2 ;; --draws) draws=$2 ;;
    *) grid_die "unknown option '$1' (see the head of $0)" ;;
  esac
  shift 2
done
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
grid_check_counts n="$n" draws="$draws"
for f in config.yaml split.txt checkpoints/best.safetensors test_eval.json; do
  [[ -f $cell/$f ]] || grid_die "$cell/$f not found (a finished cell of scripts/sweep_splits.sh, its checkpoint kept)"
done
config=$cell/config.yaml
root=$("$GRASP" train "$config" --print-config | awk '/^[^ ]/ { sec = $1 } sec == "data:" && $1 == "root:" { print $2; exit }')
mkdir -p "$out/runs"

# The fold's training side (every image of the folder but the cell's "test" lines of split.txt) and
# the cell's labelled ids ("labelled" lines).
find "$root" -name 'pcd[0-9]*r.png' -printf '%f\n' | sed 's/r\.png$//' | sort > "$out/all_ids.txt"
awk '$1 == "test" { print $2 }' "$cell/split.txt" | sort > "$out/test_ids.txt"
comm -23 "$out/all_ids.txt" "$out/test_ids.txt" > "$out/train_ids.txt"
awk '$1 == "labelled" { print $2 }' "$cell/split.txt" | sort > "$out/start_ids.txt"
[[ -s $out/start_ids.txt ]] || grid_die "$cell/split.txt lists no labelled image"
comm -23 "$out/train_ids.txt" "$out/start_ids.txt" > "$out/candidate_ids.txt"
((n <= $(wc -l < "$out/candidate_ids.txt"))) || grid_die "--n $n: only $(wc -l < "$out/candidate_ids.txt") unlabelled training images"

# The pool: every training image of the fold, labels for the starting ones only.
if [[ ! -f $out/pool/.done ]]; then
  rm -rf "$out/pool"
  while read -r id; do
    src=$(find "$root" -name "${id}r.png" -print -quit)
    [[ -n $src ]] || grid_die "image $id not found under $root"
    dir=$out/pool/$(basename "$(dirname "$src")")
    mkdir -p "$dir"
    for f in "${id}r.png" "${id}d.tiff"; do ln "$(dirname "$src")/$f" "$dir/$f" 2> /dev/null || cp "$(dirname "$src")/$f" "$dir/$f"; done
    if grep -qxF "$id" "$out/start_ids.txt"; then cp "$(dirname "$src")/${id}cpos.txt" "$(dirname "$src")/${id}cneg.txt" "$dir/"; fi
  done < "$out/train_ids.txt"
  touch "$out/pool/.done"
fi

# Suggested: the top N of grasp suggest; random: N of the candidates, draw r seeded with r.
if [[ ! -f $out/suggest.json ]]; then
  # Centre crops, as the recipe trains (the objects of Cornell frames are near the centre).
  "$GRASP" suggest --checkpoint "$cell/checkpoints/best.safetensors" --data "$out/pool" --n "$n" --crop center \
    --json "$out/suggest.json.tmp"
  mv "$out/suggest.json.tmp" "$out/suggest.json"
fi
/usr/bin/python3 - "$out/suggest.json" > "$out/suggested_ids.txt" <<'PY'
import json, sys
ranked = json.load(open(sys.argv[1]))
for item in ranked["images"]:
    print(item["id"].split("/")[-1])
PY
# ids files as data.labels=ids:FILE reads them (split.txt's "labelled ID" lines).
cat "$out/start_ids.txt" "$out/suggested_ids.txt" | sort | sed 's/^/labelled /' > "$out/labels_suggest.txt"
runs=(suggest)
for r in $(seq 1 "$draws"); do
  { cat "$out/start_ids.txt"; shuf -n "$n" --random-source=<(yes "$r") "$out/candidate_ids.txt"; } | sort |
    sed 's/^/labelled /' > "$out/labels_random_r$r.txt"
  runs+=("random_r$r")
done

# As OUT was given (relative to here, or absolute): each run's config.yaml names its ids file relative
# to itself then, so a record made with a relative OUT is portable.
for run in "${runs[@]}"; do
  grid_run "$out/runs/$run" "$config" "${extra[@]}" --set "data.labels=ids:$out/labels_$run.txt"
done

{
  echo "# suggest vs random: $n images added to the $(wc -l < "$out/start_ids.txt") labelled of $cell"
  echo
  echo "Ranking model: $cell/checkpoints/best.safetensors; recipe: $config with data.labels replaced."
  echo "Command: scripts/suggest_vs_random.sh $cell $out --n $n --draws $draws${extra[*]:+ -- ${extra[*]}}"
  echo
  echo "| run | labelled images | test correct | accuracy | Wilson 95 % |"
  echo "|---|---:|---:|---:|---|"
  for run in "${runs[@]}"; do
    /usr/bin/python3 - "$out/runs/$run/test_eval.json" "$run" "$(wc -l < "$out/labels_$run.txt")" <<'PY'
import json, math, sys
r = json.load(open(sys.argv[1]))
r = r[0] if isinstance(r, list) else r
k, m = r["correct"], r["images"]
z = 1.959964
p = k / m
c = (p + z * z / (2 * m)) / (1 + z * z / m)
h = z * math.sqrt(p * (1 - p) / m + z * z / (4 * m * m)) / (1 + z * z / m)
print(f"| {sys.argv[2]} | {sys.argv[3]} | {k}/{m} | {100 * p:.1f} % | {100 * (c - h):.1f} % - {100 * (c + h):.1f} % |")
PY
  done
  echo
  echo "Paired on the same 15 test images (McNemar's exact two-sided test on the discordant images):"
  echo
  echo "| A | B | A right, B wrong | B right, A wrong | McNemar p |"
  echo "|---|---|---:|---:|---:|"
  /usr/bin/python3 - "$cell/test_eval.json" "$out/runs" "${runs[@]}" <<'PY'
import json, math, sys
def outcomes(path):
    r = json.load(open(path))
    r = r[0] if isinstance(r, list) else r
    return {i["id"]: bool(i["success"]) for i in r["per_image"]}
def mcnemar(a, b):
    n, k = a + b, min(a, b)
    return 1.0 if n == 0 else min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n)
start, runs = outcomes(sys.argv[1]), sys.argv[3:]
res = {r: outcomes(f"{sys.argv[2]}/{r}/test_eval.json") for r in runs}
pairs = [("suggest", r) for r in runs if r != "suggest"] + [(r, "start (the cell's 6 labels)") for r in runs]
for a, b in pairs:
    x, y = res[a], (start if b.startswith("start") else res[b])
    ab = sum(x[i] and not y[i] for i in x)
    ba = sum(y[i] and not x[i] for i in x)
    print(f"| {a} | {b} | {ab} | {ba} | {mcnemar(ab, ba):.3f} |")
PY
} > "$out/result.md"
cat "$out/result.md"
