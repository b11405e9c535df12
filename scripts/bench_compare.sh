#!/usr/bin/env bash
# GI-NNet and RGI-NNet training steps (batch 8) and GI-NNet inference (batch 1): `grasp bench` next to PyTorch on this
# machine, with the same thread count, printed side by side with the ratio. A measurement tool,
# not a test. Needs Debian's python3-torch (apt-get install python3-torch) for the PyTorch column.
#
#   scripts/bench_compare.sh [THREADS] [TORCH_REPEATS]      (defaults: 2, 3)
#
# Writes bench_compare.json / bench_compare.md into OUT_DIR (default runs/bench_compare).
set -euo pipefail
cd "$(dirname "$0")/.."
threads=${1:-2}
torch_repeats=${2:-3}
GRASP=${GRASP:-build/grasp}
PYTHON=${PYTHON:-/usr/bin/python3}
out=${OUT_DIR:-runs/bench_compare}
mkdir -p "$out"
[[ -x $GRASP ]] || { echo "bench_compare: $GRASP not found (run scripts/setup.sh or set GRASP)" >&2; exit 1; }
if ! "$PYTHON" -c "import torch" 2>/dev/null; then
  echo "bench_compare: PyTorch not importable by $PYTHON; install it with: sudo apt-get install python3-torch" >&2
  exit 1
fi

echo "bench_compare: grasp bench ($threads threads)" >&2
OMP_NUM_THREADS=$threads OMP_WAIT_POLICY=passive "$GRASP" bench --only gemm,ginnet_train,ginnet_infer,rginnet_train \
  --json "$out/grasp.json" > "$out/grasp.md"
echo "bench_compare: PyTorch ($threads threads, $torch_repeats training steps; about a minute each on 2 cores)" >&2
OMP_NUM_THREADS=$threads "$PYTHON" scripts/bench_torch.py --threads "$threads" --repeats "$torch_repeats" --rginnet > "$out/torch.json"

"$PYTHON" - "$out" <<'PY'
import json, platform, sys
out = sys.argv[1]
g = json.load(open(f"{out}/grasp.json"))
t = json.load(open(f"{out}/torch.json"))
rows = [("training step, batch 8 (s)", "ginnet_train_step_s", "{:.3f}"),
        ("inference, batch 1 (ms)", "ginnet_infer_ms", "{:.1f}"),
        ("peak RSS, training (MiB)", "ginnet_train_peak_rss_mb", "{:.0f}"),
        ("RGI-NNet RGB training step, batch 8 (s)", "rginnet_train_step_s", "{:.3f}")]
lines = [f"CPU: {g['cpu']}; grasp {g['threads']} threads, PyTorch {t['torch_version']} {t['threads']} threads; "
         f"same-run Eigen SGEMM {g['gemm_gflops']:.1f} GFLOP/s", "",
         "| GI-NNet RGB-D 224x224 | grasp | PyTorch | PyTorch / grasp |", "|---|---:|---:|---:|"]
for name, key, fmt in rows:
    lines.append(f"| {name} | {fmt.format(g[key])} | {fmt.format(t[key])} | {t[key] / g[key]:.1f}x |")
text = "\n".join(lines) + "\n"
open(f"{out}/bench_compare.md", "w").write(text)
json.dump({"grasp": g, "torch": t}, open(f"{out}/bench_compare.json", "w"), indent=2)
print(text)
PY
