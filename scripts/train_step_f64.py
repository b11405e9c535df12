#!/usr/bin/env python3
"""The golden GI-NNet training step, recomputed in float32 and float64 with PyTorch, to measure how
far float32 rounding moves each parameter gradient (what tolerance a parity test can ask for).

Reads, in place, ../shared/weights/ginnet_authors_epoch06.safetensors, the golden inputs and
../shared/golden/ginnet_train_step.safetensors (GRASP_SHARED_DIR overrides ../shared). Prints, per
parameter, the relative difference (norm of difference / norm) of the golden float32 gradient and
of this float32 run against the float64 run. With --out F also writes the float64 gradients of the
listed tensors (--keys, default the stem) as float32 safetensors, for tests/nn/train_step_test.cpp.
Needs Debian's python3-torch and python3-numpy.
"""
import argparse
import json
import os
import struct
import sys

import numpy as np
import torch
import torch.nn.functional as F

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_torch import GINNet  # noqa: E402

DTYPES = {"F32": np.float32, "F64": np.float64, "I64": np.int64}


def read_safetensors(path):
    with open(path, "rb") as f:
        n = struct.unpack("<Q", f.read(8))[0]
        header = json.loads(f.read(n))
        data = f.read()
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        a, b = v["data_offsets"]
        out[k] = np.frombuffer(data[a:b], dtype=DTYPES[v["dtype"]]).reshape(v["shape"])
    return out


def write_safetensors(path, tensors, metadata):
    header, blobs, off = {"__metadata__": metadata}, [], 0
    for k in sorted(tensors):
        b = np.ascontiguousarray(tensors[k], dtype=np.float32).tobytes()
        header[k] = {"dtype": "F32", "shape": list(tensors[k].shape), "data_offsets": [off, off + len(b)]}
        blobs.append(b)
        off += len(b)
    h = json.dumps(header, separators=(",", ":")).encode()
    h += b" " * ((8 - len(h) % 8) % 8)
    with open(path, "wb") as f:
        f.write(struct.pack("<Q", len(h)) + h + b"".join(blobs))


def step_grads(dtype, weights, x, t):
    torch.manual_seed(0)
    model = GINNet().to(dtype)
    sd = {k: torch.from_numpy(np.array(v)).to(dtype if v.dtype != np.int64 else torch.int64) for k, v in weights.items()}
    model.load_state_dict(sd, strict=True)
    model.train()
    for m in model.modules():
        if isinstance(m, torch.nn.Dropout):
            m.p = 0.0  # the golden step has every dropout off
    xs, ts = torch.from_numpy(x).to(dtype), torch.from_numpy(t).to(dtype)
    out = model(xs)
    loss = sum(F.smooth_l1_loss(o, ts[:, i:i + 1]) for i, o in enumerate(out))
    model.zero_grad()
    loss.backward()
    return float(loss), {k: p.grad.double().numpy() for k, p in model.named_parameters()}


def rel(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


def main():
    shared = os.environ.get("GRASP_SHARED_DIR", "../shared")
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out")
    ap.add_argument("--keys", default="conv1.weight,conv1.bias,bn1.weight,bn1.bias,conv2.weight,conv2.bias,"
                                      "bn2.weight,bn2.bias,conv3.weight,conv3.bias,bn3.weight,bn3.bias")
    a = ap.parse_args()
    torch.set_num_threads(2)
    weights = read_safetensors(f"{shared}/weights/ginnet_authors_epoch06.safetensors")
    io = read_safetensors(f"{shared}/golden/cornell_inputs_targets.safetensors")
    golden = read_safetensors(f"{shared}/golden/ginnet_train_step.safetensors")
    x = np.stack([io["pcd0100.input"], io["pcd0101.input"]])
    t = np.stack([io["pcd0100.target"], io["pcd0101.target"]])
    loss64, g64 = step_grads(torch.float64, weights, x, t)
    loss32, g32 = step_grads(torch.float32, weights, x, t)
    print(f"loss: float64 {loss64:.9f}, float32 {loss32:.9f}, golden {float(golden['loss']):.9f}")
    print(f"{'parameter':32s} {'golden vs f64':>14s} {'f32 vs f64':>12s}")
    worst = []
    for k in g64:
        gk = golden[f"grad.{k}"].astype(np.float64)
        worst.append((rel(gk, g64[k]), k))
        print(f"{k:32s} {rel(gk, g64[k]):14.3e} {rel(g32[k], g64[k]):12.3e}")
    worst.sort(reverse=True)
    print("largest golden vs float64:", ", ".join(f"{k} {e:.2e}" for e, k in worst[:6]))
    if a.out:
        keys = a.keys.split(",")
        write_safetensors(a.out, {f"grad64.{k}": g64[k] for k in keys},
                          {"what": "float64 PyTorch gradients of the golden GI-NNet training step (scripts/train_step_f64.py)",
                           "torch": torch.__version__})
        print("wrote", a.out)


if __name__ == "__main__":
    main()
