# The grid runner shared by scripts/sweep_splits.sh and scripts/cross_validate.sh (sourced, not run):
# one resumable run directory per cell, the routes that run many cells (here one after the other,
# GNU parallel on this machine or on ssh hosts, a Slurm job array), and progress with an ETA.
#
# The caller sets GRID_TAG (the prefix of every message, e.g. sweep_splits), GRASP (the binary) and,
# for progress, GRID_PLAN (a file: one planned run directory a line, written by grid_plan).

# grid_say MESSAGE...: one line on stdout, prefixed with the tag.
grid_say() { echo "$GRID_TAG: $*"; }
# grid_die MESSAGE...: one line on stderr, then exit 1.
grid_die() { echo "$GRID_TAG: $*" >&2; exit 1; }

# grid_minutes DIR: the training minutes of a run (the sum of metrics.csv's last column, seconds).
grid_minutes() {
  awk -F, 'NR > 1 && NF > 1 { s += $NF } END { printf "%.1f\n", s / 60 }' "$1/metrics.csv" 2> /dev/null || echo 0
}

# grid_check_config DIR ARGS...: DIR's config.yaml must be what `grasp train ARGS` resolves to;
# a run directory made by another config (or other options) would otherwise be mixed in.
grid_check_config() {
  local dir=$1; shift
  [[ -f $dir/config.yaml ]] || return 0
  local want have
  # train.threads aside: how many cores ran it does not make it another recipe.
  want=$("$GRASP" train "$@" --print-config | grep -v '^  threads: ') ||
    grid_die "cannot resolve the configuration of $dir"
  # Read back through the same loader, so that keys added since it was trained take their defaults.
  have=$("$GRASP" train "$dir/config.yaml" --print-config | grep -v '^  threads: ') ||
    grid_die "$dir/config.yaml: cannot be read as a grasp config"
  if [[ $want != "$have" ]]; then
    local first
    first=$(diff <(echo "$want") <(echo "$have") | grep '^>' | head -n 1 | sed 's/^> *//' || true)
    grid_die "$dir was trained with another configuration (its config.yaml has '$first'); use another output folder or remove $dir"
  fi
}

# grid_run DIR ARGS...: train DIR with `grasp train ARGS` (or resume it, or skip it when it has
# test_eval.json), its output in DIR/stdout.log and its start and end time appended to DIR/wall.txt;
# then a progress line when GRID_PLAN is set.
grid_run() {
  local dir=$1; shift
  local name
  name=$(basename "$dir")
  # A cell (a folder of cells/) by its name; another run (a VQ-VAE) with its folder's parent: vqvae/k1.
  [[ $(basename "$(dirname "$dir")") == cells ]] || name=$(basename "$(dirname "$dir")")/$name
  grid_check_config "$dir" "$@"
  if [[ -f $dir/test_eval.json ]]; then grid_say "$name already done"; return 0; fi
  mkdir -p "$dir"
  local status=0 t0
  t0=$(date +%s)
  if [[ -f $dir/checkpoints/last.safetensors ]]; then
    grid_say "resuming $name"
    "$GRASP" train --resume "$dir" --quiet >> "$dir/stdout.log" 2>&1 || status=$?
  else
    grid_say "$name"
    "$GRASP" train "$@" --out "$dir" --quiet > "$dir/stdout.log" 2>&1 || status=$?
  fi
  echo "$t0 $(date +%s)" >> "$dir/wall.txt"  # this session's wall clock, for the record's wall-hours
  if ((status)); then
    echo "$GRID_TAG: $name failed (see $dir/stdout.log: $(tail -n 1 "$dir/stdout.log"))" >&2
    return 1
  fi
  if grep -qxF "$dir" "${GRID_PLAN:-/dev/null}" 2> /dev/null; then grid_progress "$name"
  else grid_say "$name finished in $(grid_minutes "$dir") min"; fi
}

# grid_plan FILE JOBS DIR...: records the planned run directories (and the jobs in parallel) for
# the progress lines, and prints how many there are, how many are left and an estimate of the hours
# (from the runs already finished in this plan; without one, from GRID_MINUTES_GUESS minutes a run).
grid_plan() {
  local file=$1 jobs=$2; shift 2
  { echo "jobs $jobs"; printf '%s\n' "$@"; } > "$file.tmp$$" && mv "$file.tmp$$" "$file"
  local left=0 done_min=0 done=0 d
  for d in "$@"; do
    if [[ -f $d/test_eval.json ]]; then
      done=$((done + 1)); done_min=$(awk -v a="$done_min" -v b="$(grid_minutes "$d")" 'BEGIN { print a + b }')
    else left=$((left + 1)); fi
  done
  awk -v n=$# -v left=$left -v done=$done -v dm="$done_min" -v guess="${GRID_MINUTES_GUESS:-30}" -v j="$jobs" -v tag="$GRID_TAG" \
    'BEGIN { per = done > 0 ? dm / done : guess;
             printf "%s: %d planned, %d finished, %d to train: about %.1f h at %d at a time (%.0f min a run, %s)\n",
                    tag, n, done, left, left * per / 60 / j, j, per,
                    (done > 0 ? "the mean of the finished ones" : "a guess: no run of this plan has finished yet") }'
}

# grid_progress NAME: "[done/planned] NAME finished in M min, C/N correct; about H h left" (runs of the
# plan only; grid_run says when another run, such as a VQ-VAE, has finished).
grid_progress() {
  [[ -n ${GRID_PLAN:-} && -f $GRID_PLAN ]] || return 0
  awk -v name="$1" -v tag="$GRID_TAG" '
    NR == 1 { jobs = $2; next }
    { n++; dir = $0; cmd = "test -f \"" dir "/test_eval.json\""
      if (system(cmd) == 0) {
        done++; m = 0; f = dir "/metrics.csv"; first = 1
        while ((getline line < f) > 0) { if (first) { first = 0; continue } k = split(line, a, ","); m += a[k] / 60 }
        close(f); mins += m
        if (dir ~ ("/" name "$")) { mine = m; ev = dir "/test_eval.json"
          while ((getline line < ev) > 0) {
            if (line ~ /^  "correct"/) { gsub(/[^0-9]/, "", line); c = line }
            if (line ~ /^  "images"/) { gsub(/[^0-9]/, "", line); t = line } }
          close(ev) }
      } }
    END { if (t == "") exit  # not a run of the plan (a VQ-VAE pretraining): no line
          left = n - done
          printf "%s: [%d/%d] %s finished in %.1f min, %s/%s correct; about %.1f h left\n",
                 tag, done, n, name, mine, c, t, (done > 0 ? left * mins / done / 60 / jobs : 0) }' "$GRID_PLAN"
}

# grid_dispatch JOBS HOSTS JOBLOG TEMPLATE NAME...: runs the shell line TEMPLATE with {} replaced by
# each NAME, one after the other (JOBS 1, no HOSTS) or through GNU parallel, JOBS at a time here or on
# each host of HOSTS (GNU parallel's sshloginfile). Returns non-zero when a run failed; the others still run.
grid_dispatch() {
  local jobs=$1 hosts=$2 joblog=$3 template=$4; shift 4
  local failed=0 n
  if [[ $jobs == 1 && -z $hosts ]]; then
    for n in "$@"; do (eval "${template//\{\}/$n}") || failed=1; done
    return $failed
  fi
  command -v parallel > /dev/null ||
    grid_die "--jobs/--sshloginfile need GNU parallel (apt-get install parallel, or scripts/setup.sh)"
  local -a popts=(--will-cite --halt never --line-buffer --jobs "$jobs" --joblog "$joblog")
  [[ -n $hosts ]] && popts+=(--sshloginfile "$hosts")
  [[ -n ${GRID_TAGSTRING:-} ]] && popts+=(--tagstring "$GRID_TAGSTRING")
  parallel "${popts[@]}" "$template" ::: "$@" || failed=1
  return $failed
}

# grid_squote TEXT: TEXT in single quotes for a shell line (a Slurm --wrap).
grid_squote() { printf "'%s'" "${1//\'/\'\\\'\'}"; }

# grid_check_counts NAME=VALUE...: each VALUE a positive whole number.
grid_check_counts() {
  local kv
  for kv in "$@"; do
    [[ ${kv#*=} =~ ^[1-9][0-9]*$ ]] || grid_die "--${kv%%=*} expects a positive count, got '${kv#*=}'"
  done
}
