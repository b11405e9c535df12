#!/usr/bin/env bash
# GI-NNet training step (batch 8) and inference (batch 1), RGI-NNet training step: `grasp bench` (ours),
# the same GI-NNet written in oneDNN primitives (build/onednn_ginnet, the anchor of issue 22) and
# PyTorch, in one run on this machine with the same thread count, printed side by side with ratios.
# A measurement tool, not a test.
#
#   scripts/bench_compare.sh [THREADS] [TORCH_REPEATS] [ONEDNN_REPEATS]      (defaults: 2, 3, 3)
#
# oneDNN column: build/onednn_ginnet (ONEDNN=path to override), built when Debian's libdnnl-dev is
#   installed (scripts/setup.sh installs it); "not built" otherwise. Median of ONEDNN_REPEATS Google
#   Benchmark repetitions, each after one untimed warm-up step.
# PyTorch column: scripts/bench_torch.py through /usr/bin/python3 (PYTHON=... to override) when torch
#   is importable (apt-get install python3-torch); "not installed" otherwise. Debian's python3-torch is
#   built without oneDNN (mkldnn), so it is far slower than a PyTorch wheel; the oneDNN column is what
#   a PyTorch CPU build with oneDNN calls for its convolutions.
#
# Python column: scripts/bench_python.py (the ginnet module in build/python, PYTHON's numpy) when the
#   module is built: Model.predict at batch 1 (crop center, 224 px) and Model.forward beside grasp's own
#   inference case, same thread count; "not built" otherwise. Keys python_predict_ms, python_forward_ms.
# Writes into OUT_DIR (default runs/bench_compare): grasp.json (`grasp bench --json`), onednn.json
# (Google Benchmark JSON), torch.json, bench.json (grasp's flat keys plus onednn_ginnet_train_step_s and
# onednn_ginnet_infer_ms: `grasp bench --json` itself never links oneDNN, so the two keys are merged
# here), bench_compare.json (all three) and bench_compare.md (the table).
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-2}
torch_repeats=${2:-3}
onednn_repeats=${3:-3}
GRASP=${GRASP:-build/grasp}
ONEDNN=${ONEDNN:-build/onednn_ginnet}
PYTHON=${PYTHON:-/usr/bin/python3}
CASES=${CASES:-gemm,ginnet_train,ginnet_infer,rginnet_train}
out=${OUT_DIR:-runs/bench_compare}
mkdir -p "$out"
rm -f "$out/onednn.json" "$out/torch.json"
[[ -x $GRASP ]] || { echo "bench_compare: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
load_before=$(cut -d' ' -f1-3 /proc/loadavg)

echo "bench_compare: grasp bench ($threads threads)" >&2
OMP_NUM_THREADS=$threads OMP_WAIT_POLICY=passive "$GRASP" bench --only "$CASES" --json "$out/grasp.json" > "$out/grasp.md"

onednn_note=""
if [[ -x $ONEDNN ]]; then
  echo "bench_compare: oneDNN ($threads threads, $onednn_repeats repetitions)" >&2
  OMP_NUM_THREADS=$threads OMP_WAIT_POLICY=passive "$ONEDNN" --benchmark_format=json \
    --benchmark_repetitions="$onednn_repeats" --benchmark_report_aggregates_only=true > "$out/onednn.json"
else
  onednn_note="oneDNN: not built ($ONEDNN missing; apt-get install libdnnl-dev ocl-icd-opencl-dev, then cmake --build build --target onednn_ginnet)"
  echo "bench_compare: $onednn_note" >&2
fi

torch_note=""
if "$PYTHON" -c "import torch" 2>/dev/null; then
  echo "bench_compare: PyTorch ($threads threads, $torch_repeats training steps; Debian's build: about a minute each on 2 cores)" >&2
  rg=(); [[ $CASES == *rginnet_train* ]] && rg=(--rginnet)
  OMP_NUM_THREADS=$threads "$PYTHON" scripts/bench_torch.py --threads "$threads" --repeats "$torch_repeats" "${rg[@]}" > "$out/torch.json"
else
  torch_note="PyTorch: not installed (apt-get install python3-torch)"
  echo "bench_compare: $torch_note" >&2
fi
python_note=""
rm -f "$out/python.json"
if compgen -G "build/python/ginnet/_ginnet*.so" > /dev/null; then
  echo "bench_compare: Python module ($threads threads)" >&2
  OMP_NUM_THREADS=$threads OMP_WAIT_POLICY=passive PYTHONPATH=build/python "$PYTHON" scripts/bench_python.py > "$out/python.json"
else
  python_note="Python: the ginnet module is not built (build/python/ginnet; needs pybind11-dev)"
  echo "bench_compare: $python_note" >&2
fi
load_after=$(cut -d' ' -f1-3 /proc/loadavg)

"$PYTHON" - "$out" "$load_before" "$load_after" "$onednn_note" "$torch_note" "$python_note" <<'PY'
import json, os, sys
out, load_before, load_after, onednn_note, torch_note, python_note = sys.argv[1:7]
g = json.load(open(f"{out}/grasp.json"))

def load(name):
    p = f"{out}/{name}"
    return json.load(open(p)) if os.path.exists(p) else None

def gbench_median(j, prefix):
    """The median entry of a Google Benchmark case (aggregates, or the middle plain run) and its real time in s."""
    scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}
    runs = [b for b in j["benchmarks"] if b["name"].startswith(prefix)]
    med = [b for b in runs if b.get("aggregate_name") == "median"]
    plain = sorted([b for b in runs if b.get("run_type", "iteration") == "iteration"], key=lambda b: b["real_time"])
    pick = med[0] if med else (plain[len(plain) // 2] if plain else None)
    return (None, None) if pick is None else (pick, pick["real_time"] * scale[pick["time_unit"]])

d = load("onednn.json")
o = {}
if d:
    tr, train = gbench_median(d, "BM_OneDnnGinnetTrainStep/8")
    _, infer = gbench_median(d, "BM_OneDnnGinnetInfer/1")
    if train is not None:
        o["ginnet_train_step_s"] = train
        if tr.get("peak_rss_mb"):
            o["ginnet_train_peak_rss_mb"] = tr["peak_rss_mb"]
    if infer is not None:
        o["ginnet_infer_ms"] = infer * 1e3
    o["library"] = next((b.get("label", "") for b in d["benchmarks"] if b.get("label")), "")
t = load("torch.json") or {}

merged = dict(g)
if "ginnet_train_step_s" in o:
    merged["onednn_ginnet_train_step_s"] = o["ginnet_train_step_s"]
if "ginnet_infer_ms" in o:
    merged["onednn_ginnet_infer_ms"] = o["ginnet_infer_ms"]
py = load("python.json") or {}
for k in ("python_predict_ms", "python_forward_ms"):
    if k in py:
        merged[k] = py[k]
json.dump(merged, open(f"{out}/bench.json", "w"), indent=2)

rows = [("GI-NNet training step, batch 8 (s)", "ginnet_train_step_s", "{:.3f}"),
        ("GI-NNet inference, batch 1 (ms)", "ginnet_infer_ms", "{:.1f}"),
        ("GI-NNet peak RSS, training (MiB)", "ginnet_train_peak_rss_mb", "{:.0f}"),
        ("RGI-NNet RGB training step, batch 8 (s)", "rginnet_train_step_s", "{:.3f}")]

def cell(src, key, fmt):
    return fmt.format(src[key]) if key in src else "-"

def ratio(src, key):
    return f"{src[key] / g[key]:.2f}x" if key in src and g.get(key) else "-"

head = f"CPU: {g['cpu']}; {g['threads']} threads; load average {load_before} before, {load_after} after"
if "gemm_gflops" in g:
    head += f"; same-run Eigen SGEMM {g['gemm_gflops']:.1f} GFLOP/s"
lines = [head]
if o.get("library"):
    lines.append(f"oneDNN: {o['library']}")
if t.get("torch_version"):
    lines.append(f"PyTorch: {t['torch_version']}, {t['threads']} threads")
for note in (onednn_note, torch_note, python_note):
    if note:
        lines.append(note)
lines += ["", "| case | ours | oneDNN | PyTorch | oneDNN / ours | PyTorch / ours |", "|---|---:|---:|---:|---:|---:|"]
for name, key, fmt in rows:
    if key not in g:
        continue
    lines.append(f"| {name} | {fmt.format(g[key])} | {cell(o, key, fmt)} | {cell(t, key, fmt)} | {ratio(o, key)} | {ratio(t, key)} |")
lines.append("")
lines.append("Ratios above 1 mean ours is faster (or smaller).")
if py and "ginnet_infer_ms" in g:
    lines += ["", "| from Python, GI-NNet batch 1 | ms | / grasp bench inference |", "|---|---:|---:|"]
    for name, key in (("Model.predict, crop center 224 px", "python_predict_ms"), ("Model.forward [1, 4, 224, 224]", "python_forward_ms")):
        lines.append(f"| {name} | {py[key]:.1f} | {py[key] / g['ginnet_infer_ms']:.3f} |")
text = "\n".join(lines) + "\n"
open(f"{out}/bench_compare.md", "w").write(text)
json.dump({"grasp": g, "onednn": d, "torch": t or None, "python": py or None, "load_average": [load_before, load_after]},
          open(f"{out}/bench_compare.json", "w"), indent=2)
print(text)
PY
