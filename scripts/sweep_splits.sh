#!/usr/bin/env bash
# The split-ratio sweep: RGI-NNet against GI-NNet RGB and RGB-D at several labelled fractions, over
# K folds and S label draws, so that every image is tested once per (method, fraction, seed).
#
#   scripts/sweep_splits.sh CONFIG OUT [--folds 5] [--seeds 1] [--fractions 0.1,0.3,0.5,0.7,0.9]
#       [--methods rginnet,ginnet_rgb,ginnet_rgbd,mean_teacher,self_training,synth_pretrain] [--protocol honest|paper]
#       [--jobs J] [--sshloginfile FILE] [--slurm] [--vqvae-config FILE] [--synth-config FILE] [-- grasp train options]
#
# CONFIG is a grasp config (configs/rginnet_cornell.yaml): its data, schedule and loss serve every
# cell. Fold k of K tests the images of data.split=fold:k/K:SPLIT_SEED (SPLIT_SEED=1) and trains on
# the rest. Cell kK_fF_METHOD_sS trains in OUT/cells/ with data.labels=train:F:S (seed S's draw of
# the fold's training images: nested across fractions, the same images for every method), the
# config's epochs x steps_per_epoch at every fraction (the comparison is about labels, not compute)
# and no model selection (the last epoch), then is evaluated once on the fold's test images.
# --protocol honest (default): each fold's VQ-VAE (--vqvae-config, default configs/vqvae_cornell.yaml)
# pretrains on that fold's training side only (OUT/vqvae/kK). --protocol paper: what the original
# scripts did, to measure how much it adds: one VQ-VAE on every image, test images included
# (OUT/vqvae/all), and each cell's epoch selected on its test images. An OUT holds one protocol
# (OUT/sweep_protocol.txt); the report of a paper-protocol OUT says so in its first line.
# An RGI-NNet cell trains its fold's VQ-VAE first when no cell has (under a lock, once). A
# synth_pretrain cell starts from GI-NNet RGB-D pretrained on SYNTH_SCENES (default 1000) `grasp synth`
# scenes (--synth-config, default configs/synth_pretrain_cornell.yaml; OUT/synth/pretrain, its weights
# in weights.safetensors; no real image seen, so one for every fold), trained first when missing.
# Resumable: a run with test_eval.json is skipped, one with checkpoints/last.safetensors resumed, and
# a run folder made by another configuration is an error. Prints the plan (cells, hours) first and
# a progress line with the time left after each cell.
# Cells are processes of one thread each, one at a time by default. --jobs J hands them to GNU
# parallel, J at a time on this machine; --sshloginfile FILE (one ssh login a line, ':' is this
# machine) J at a time on each host, which must see this repository, the data and OUT at the same
# absolute paths; OUT/parallel_joblog.tsv records where each ran. --slurm trains nothing: it prints
# a Slurm job-array script (task i trains cell i). Every route trains a cell with the one-cell
# entry point of this script (NAME: kK_fF_METHOD_sS, or vqvae_kK / vqvae_all / synth):
#   scripts/sweep_splits.sh CONFIG OUT [same options] --cell NAME [-- grasp train options]
# Then `grasp sweep-report OUT` writes OUT/sweep.{md,csv,png}. GRASP (default build/grasp) picks the
# binary; VQ_THREADS (default 1) the VQ-VAE's threads, SYNTH_THREADS (1) the pretraining's; GRID_MINUTES_GUESS the first ETA's minutes a cell.
set -euo pipefail
cd "$(dirname "$0")/.."
source scripts/lib/grid.sh
GRID_TAG=sweep_splits
usage() { awk 'NR > 1 && !/^#/ { exit } NR > 1 { sub(/^# ?/, ""); print }' "$0"; exit 2; }
[[ $# -lt 2 ]] && usage
GRASP=${GRASP:-build/grasp}
SPLIT_SEED=${SPLIT_SEED:-1}
config=$1 out=$2
shift 2
fractions=0.1,0.3,0.5,0.7,0.9 folds=5 seeds=1 methods=rginnet,ginnet_rgb,ginnet_rgbd jobs=1 protocol=honest
vq_config=configs/vqvae_cornell.yaml synth_config=configs/synth_pretrain_cornell.yaml hosts= slurm=0 cell=
while [[ $# -gt 0 && $1 != -- ]]; do
  [[ $1 == --slurm ]] && { slurm=1; shift; continue; }
  [[ $# -ge 2 ]] || { echo "sweep_splits: $1 expects a value" >&2; usage; }
  case $1 in
    --fractions) fractions=$2 ;;
    --folds) folds=$2 ;;
    --seeds) seeds=$2 ;;
    --methods) methods=$2 ;;
    --protocol) protocol=$2 ;;
    --jobs) jobs=$2 ;;
    --vqvae-config) vq_config=$2 ;;
    --synth-config) synth_config=$2 ;;
    --sshloginfile) hosts=$2 ;;
    --cell) cell=$2 ;;
    *) echo "sweep_splits: unknown option '$1'" >&2; usage ;;
  esac
  shift 2
done
[[ $# -gt 0 && $1 == -- ]] && shift
extra=("$@")
[[ -x $GRASP ]] || grid_die "$GRASP not found (run scripts/setup.sh or set GRASP)"
[[ -f $config ]] || grid_die "config $config not found"
[[ -f $vq_config ]] || grid_die "VQ-VAE config $vq_config not found"
[[ -f $synth_config ]] || grid_die "synthetic pretraining config $synth_config not found"
grid_check_counts seeds="$seeds" jobs="$jobs" folds="$folds"
[[ $protocol == honest || $protocol == paper ]] || grid_die "--protocol expects honest or paper, got '$protocol'"
[[ -z $hosts || -f $hosts ]] || grid_die "sshloginfile $hosts not found"
((slurm)) && [[ -n $hosts ]] && grid_die "--slurm and --sshloginfile exclude each other"
IFS=, read -r -a fraction_list <<< "$fractions"
IFS=, read -r -a method_list <<< "$methods"
for m in "${method_list[@]}"; do
  case $m in rginnet|ginnet_rgb|ginnet_rgbd|mean_teacher|self_training|synth_pretrain) ;;
    *) grid_die "unknown method '$m' (known: rginnet, ginnet_rgb, ginnet_rgbd, mean_teacher, self_training, synth_pretrain)" ;; esac
done
for f in "${fraction_list[@]}"; do
  awk -v f="$f" 'BEGIN { exit !(f ~ /^[0-9.]+$/ && f > 0 && f <= 1) }' ||
    grid_die "--fractions expects labelled fractions in (0, 1], got '$f'"
done

# The resolved grasp config (--set options applied) names the data.
resolved=$("$GRASP" train "$config" --print-config "${extra[@]}" --set model.vqvae_checkpoint=set-per-cell)
value() { awk -v s="$1" -v k="$2" '/^[^ ]/ { sec = $1 } sec == s":" && $1 == k":" { print $2; exit }' <<< "$resolved"; }
root=$(value data root) dataset=$(value data dataset)
fold_split() { echo "fold:$1/$folds:$SPLIT_SEED"; }

# One OUT, one protocol and one fold count: the report never pools runs of two protocols. Checked (and
# written by the first run) before anything trains.
stamp="protocol $protocol, $folds folds (split seed $SPLIT_SEED)"
check_stamp() {
  if [[ -f $out/sweep_protocol.txt ]]; then
    [[ $(< "$out/sweep_protocol.txt") == "$stamp" ]] ||
      grid_die "$out holds a sweep with $(< "$out/sweep_protocol.txt"), not $stamp: use another OUT for it"
  else
    mkdir -p "$out/cells" && echo "$stamp" > "$out/sweep_protocol.txt"
  fi
}

vq_name() { if [[ $protocol == paper ]]; then echo vqvae_all; else echo "vqvae_k$1"; fi; }
vq_dir() { local n; n=$(vq_name "$1"); echo "$out/vqvae/${n#vqvae_}"; }

# The grasp train options of one VQ-VAE (vqvae_kK: fold K's training side; vqvae_all: every image, the
# paper's), in the array vq_args.
set_vq_args() {
  local name=$1 split
  local -a leak=()
  if [[ $name == vqvae_all ]]; then
    [[ $protocol == paper ]] || grid_die "vqvae_all is the paper protocol's VQ-VAE; this OUT is $protocol"
    split=$(fold_split 1)
    leak=(--set data.unlabelled_include_test=true)
  else
    [[ $protocol == honest ]] || grid_die "$name is the honest protocol's VQ-VAE; this OUT is $protocol (vqvae_all)"
    split=$(fold_split "${name#vqvae_k}")
  fi
  vq_args=("$vq_config" --set "data.root=$root" --set "data.split=$split" --set "data.dataset=$dataset"
    --set train.threads="${VQ_THREADS:-1}" "${leak[@]}")
}
train_vq() {
  set_vq_args "$1"
  grid_run "$out/vqvae/${1#vqvae_}" "${vq_args[@]}"
}

# The grasp train options of cell NAME (kK_fF_METHOD_sS) in the array cell_args, its fold in cell_fold.
set_cell_args() {
  local name=$1 k f m s
  local -a arch select=()
  [[ $name =~ ^k([1-9][0-9]*)_f([^_]+)_(rginnet|ginnet_rgb|ginnet_rgbd|mean_teacher|self_training|synth_pretrain)_s([1-9][0-9]*)$ ]] ||
    grid_die "unknown cell '$name' (kK_fF_METHOD_sS, e.g. k1_f0.1_rginnet_s1, or vqvae_kK, vqvae_all, synth)"
  k=${BASH_REMATCH[1]} f=${BASH_REMATCH[2]} m=${BASH_REMATCH[3]} s=${BASH_REMATCH[4]}
  ((k <= folds)) || grid_die "cell '$name': fold $k is not within 1..$folds"
  case $m in
    rginnet) arch=(--set model.arch=rginnet --set model.input_channels=3
                   --set "model.vqvae_checkpoint=$(vq_dir "$k")/checkpoints/best.safetensors") ;;
    ginnet_rgb) arch=(--set model.arch=ginnet --set model.input_channels=3) ;;
    ginnet_rgbd) arch=(--set model.arch=ginnet --set model.input_channels=4) ;;
    # GI-NNet RGB-D with the equivariant mean teacher on the fold's unlabelled training images (semi section).
    mean_teacher) arch=(--set model.arch=ginnet --set model.input_channels=4 --set train.objective=mean_teacher) ;;
    # GI-NNet RGB-D on its labelled images and, as pseudo-labels, the confident grasps on the fold's
    # unlabelled training images of the same cell's supervised GI-NNet RGB-D (its teacher).
    self_training) arch=(--set model.arch=ginnet --set model.input_channels=4 --set train.objective=self_training
                         --set "semi.teacher_checkpoint=$out/cells/k${k}_f${f}_ginnet_rgbd_s${s}/checkpoints/best.safetensors") ;;
    # GI-NNet RGB-D as ginnet_rgbd, starting from the weights pretrained on synthetic scenes.
    synth_pretrain) arch=(--set model.arch=ginnet --set model.input_channels=4
                          --set "model.init_checkpoint=$out/synth/pretrain/weights.safetensors") ;;
  esac
  [[ $protocol == paper ]] && select=(--set train.select_on=test)
  cell_fold=$k
  cell_args=("$config" "${extra[@]}" "${arch[@]}" --set "data.split=$(fold_split "$k")" --set "data.labels=train:$f:$s"
    --set "train.seed=$s" --set data.val_fraction=0 --set train.early_stopping_patience=0 --set train.threads=1
    "${select[@]}")
}

# retrain_teacher NAME: trains the finished cell NAME again in teachers/NAME with the cell's own
# options and, when every test image gets the recorded decision, puts its weights in
# cells/NAME/checkpoints/best.safetensors (where the self-training cells' configs name them).
retrain_teacher() {
  local name=$1
  set_cell_args "$name"
  grid_run "$out/teachers/$name" "${cell_args[@]}" || return 1
  python3 - "$out/cells/$name/test_eval.json" "$out/teachers/$name/test_eval.json" << 'EOF' ||
import json, sys
recorded, again = ({i["id"]: i["success"] for i in json.load(open(p))["per_image"]} for p in sys.argv[1:])
differ = sorted(i for i in recorded if again.get(i) != recorded[i])
if differ or recorded.keys() != again.keys():
    sys.exit(f"{sys.argv[2]}: the retrained teacher decides {len(differ)} of {len(recorded)} test images "
             f"otherwise than {sys.argv[1]} ({', '.join(differ[:5])}): not the teacher of the record")
EOF
    grid_die "teacher $name not reproduced"
  mkdir -p "$out/cells/$name/checkpoints"
  cp "$out/teachers/$name/checkpoints/best.safetensors" "$out/cells/$name/checkpoints/best.safetensors.tmp$$"
  mv "$out/cells/$name/checkpoints/best.safetensors.tmp$$" "$out/cells/$name/checkpoints/best.safetensors"
  grid_say "teacher $name trained again: the recorded test decisions, weights restored"
}

# The synthetic pretraining of the synth_pretrain cells: the scenes (once, written aside then renamed),
# the run, then its best checkpoint's weights without the optimizer state (kept in the record).
train_synth() {
  local scenes=$out/synth/data
  mkdir -p "$out/synth"
  if [[ ! -d $scenes ]]; then
    rm -rf "$scenes.tmp"
    grid_say "synth: ${SYNTH_SCENES:-1000} scenes"
    "$GRASP" synth --out "$scenes.tmp" --n "${SYNTH_SCENES:-1000}" --seed 1 > "$out/synth/synth.log" 2>&1 ||
      grid_die "grasp synth failed (see $out/synth/synth.log: $(tail -n 1 "$out/synth/synth.log"))"
    mv "$scenes.tmp" "$scenes"
  fi
  grid_run "$out/synth/pretrain" "$synth_config" --set "data.root=$scenes" --set train.threads="${SYNTH_THREADS:-1}" || return 1
  [[ -f $out/synth/pretrain/checkpoints/best.safetensors ]] ||
    grid_die "$out/synth/pretrain has no checkpoints/best.safetensors to export (and no weights.safetensors)"
  "$GRASP" export --checkpoint "$out/synth/pretrain/checkpoints/best.safetensors" \
    --weights "$out/synth/pretrain/weights.safetensors.tmp$$" > /dev/null &&
    mv "$out/synth/pretrain/weights.safetensors.tmp$$" "$out/synth/pretrain/weights.safetensors"
}

# One cell by its name; every route (serial, --jobs, --sshloginfile, --slurm) comes down to this.
train_named() {
  local name=$1 vq
  if [[ $name =~ ^vqvae_(k[1-9][0-9]*|all)$ ]]; then train_vq "$name"; return; fi
  if [[ $name == synth ]]; then mkdir -p "$out/synth" && (flock 9 && train_synth) 9> "$out/synth/.lock"; return; fi
  set_cell_args "$name"
  if [[ $name == *_rginnet_* ]]; then
    # The first RGI-NNet cell of a fold trains its VQ-VAE; the others wait for it (flock).
    vq=$(vq_dir "$cell_fold")
    if [[ -f $vq/test_eval.json ]]; then
      set_vq_args "$(vq_name "$cell_fold")"
      grid_check_config "$vq" "${vq_args[@]}"
    else
      mkdir -p "$out/vqvae"
      (flock 9 && train_vq "$(vq_name "$cell_fold")") 9> "$out/vqvae/.lock_$(vq_name "$cell_fold")" || return 1
    fi
  fi
  if [[ $name == *_self_training_* ]]; then
    # Its teacher, the cell's GI-NNet RGB-D, trains first when it has not (under the cell's own lock:
    # once, whichever of its cell and the waiters comes first).
    local teacher=${name/_self_training_/_ginnet_rgbd_}
    [[ -f $out/cells/$teacher/test_eval.json ]] || train_named "$teacher" || return 1
    # The record keeps no checkpoints: on a fresh clone the teacher's result is there but not its
    # weights. It is trained again aside (teachers/, local) and must give the recorded per-image
    # test decisions before its weights take their recorded place.
    if [[ ! -f $out/cells/$teacher/checkpoints/best.safetensors ]]; then
      mkdir -p "$out/teachers"
      (flock 9 && { [[ -f $out/cells/$teacher/checkpoints/best.safetensors ]] || retrain_teacher "$teacher"; }) \
        9> "$out/teachers/.lock_$teacher" || return 1
    fi
    set_cell_args "$name"
  fi
  if [[ $name == *_synth_pretrain_* && ! -f $out/synth/pretrain/weights.safetensors ]]; then
    # The first synth_pretrain cell pretrains; the others wait for it (flock).
    mkdir -p "$out/synth"
    (flock 9 && { [[ -f $out/synth/pretrain/weights.safetensors ]] || train_synth; }) 9> "$out/synth/.lock" || return 1
  fi
  mkdir -p "$out/locks"
  (flock 9 && grid_run "$out/cells/$name" "${cell_args[@]}") 9> "$out/locks/$name"
}

GRID_PLAN=$out/plan.txt
# The one-cell entry point (what GNU parallel and the Slurm tasks run).
if [[ -n $cell ]]; then
  check_stamp
  train_named "$cell"
  exit
fi

# Up front, before anything trains: the fold count and every (fold, fraction) leave labelled images.
info=$("$GRASP" data-info --data "$root" --dataset "$dataset" 2> /dev/null) || grid_die "cannot read the data at $root (data.root)"
images=$(awk '$1 == "images:" { print $2 }' <<< "$info")
((folds >= 2 && folds <= images)) ||
  grid_die "--folds expects 2 to $images (the images of $root: each one tested once), got $folds"
for k in $(seq 1 "$folds"); do
  train=$(awk -v n="$images" -v k="$k" -v K="$folds" 'BEGIN { print n - (int(k * n / K) - int((k - 1) * n / K)) }')
  for f in "${fraction_list[@]}"; do
    awk -v f="$f" -v t="$train" 'BEGIN { exit !(int(f * t) >= 1) }' ||
      grid_die "fraction $f leaves no labelled image in fold $k/$folds (floor($f x $train training images) = 0)"
  done
done

check_stamp

# The cells in the order of --fractions, then seeds, folds and methods: the first results are whole rows.
cells=()
for f in "${fraction_list[@]}"; do
  for s in $(seq 1 "$seeds"); do
    for k in $(seq 1 "$folds"); do
      for m in "${method_list[@]}"; do cells+=("k${k}_f${f}_${m}_s$s"); done
    done
  done
done
# The one-cell command as a shell line, run from the repository's absolute path (the same on every
# host): "$cell_cmd NAME$extra_q". env: also for hosts whose login shell is not a Bourne shell.
printf -v cd_repo 'cd %q && env' "$PWD"
printf -v one_cell 'GRASP=%q SPLIT_SEED=%q bash scripts/sweep_splits.sh %q %q --folds %q --protocol %q --vqvae-config %q --synth-config %q --cell' \
  "$GRASP" "$SPLIT_SEED" "$config" "$out" "$folds" "$protocol" "$vq_config" "$synth_config"
cell_cmd="$cd_repo $one_cell"
extra_q=
((${#extra[@]})) && extra_q=" --$(printf ' %q' "${extra[@]}")"

if ((slurm)); then
  # A job-array script on stdout; nothing is trained or submitted.
  abs_out=$(cd "$out" && pwd)
  report_cmd=$(printf 'cd %q && %q sweep-report %q' "$PWD" "$GRASP" "$out")
  cat << EOF
#!/usr/bin/env bash
# Slurm job array: the ${#cells[@]} cells of scripts/sweep_splits.sh $config $out (printed by --slurm).
# Task i trains cell i with the one-cell command every route runs (resumable: a finished cell is
# skipped, so resubmitting the array trains only what is left; the first RGI-NNet task of a fold
# trains its VQ-VAE, the others wait on a file lock). Every node must see $PWD,
# the data and $abs_out at these paths. Save this script as FILE, then submit from a login node:
#   cells=\$(sbatch --parsable FILE)
#   sbatch --dependency=afterok:\$cells --job-name=sweep_report --output=$abs_out/slurm_report_%j.out --wrap $(grid_squote "$report_cmd")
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

# Every run folder already there must be this configuration's (checked before anything trains).
dirs=()
for c in "${cells[@]}"; do
  dirs+=("$out/cells/$c")
  [[ -f $out/cells/$c/config.yaml ]] || continue
  set_cell_args "$c"
  grid_check_config "$out/cells/$c" "${cell_args[@]}"
done
for d in "$out"/vqvae/*/; do
  [[ -f $d/config.yaml ]] || continue
  n=$(basename "$d")
  set_vq_args "vqvae_$n"
  grid_check_config "${d%/}" "${vq_args[@]}"
done
grid_plan "$GRID_PLAN" "$jobs" "${dirs[@]}"
failed=0
grid_dispatch "$jobs" "$hosts" "$out/parallel_joblog.tsv" "$cell_cmd {}$extra_q" "${cells[@]}" || failed=1
"$GRASP" sweep-report "$out"
exit $failed
