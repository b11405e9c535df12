#!/usr/bin/env python3
"""Loads a GI-NNet checkpoint written by `grasp train` into PyTorch (strict state dict) and compares
its eval-mode forward with `grasp forward` on the same input: evidence that our safetensors files
are the standard layout that Python readers expect (README, "Checkpoint layout").

  scripts/check_checkpoint_torch.py CHECKPOINT INPUT.safetensors KEY GRASP_FORWARD_OUT.safetensors

Parsing uses the file format only (8-byte little-endian header size, JSON header, raw data), so
it does not need the `safetensors` package (not packaged in Debian 12). Needs python3-torch.
"""
import os
import sys

import numpy as np
import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_torch import GINNet  # noqa: E402
from train_step_f64 import read_safetensors  # noqa: E402


def main():
    ckpt, inp, key, ours = sys.argv[1:5]
    tensors = read_safetensors(ckpt)
    state = {k: torch.from_numpy(np.array(v)) for k, v in tensors.items() if not k.startswith("optim.")}
    model = GINNet()
    model.load_state_dict(state, strict=True)  # raises on any missing / unexpected key or shape
    model.eval()
    x = torch.from_numpy(np.array(read_safetensors(inp)[key]))
    if x.dim() == 3:
        x = x[None]
    with torch.no_grad():
        out = dict(zip(["pos", "cos", "sin", "width"], model(x)))
    expect = read_safetensors(ours)
    worst = max(float(np.abs(out[k].numpy().reshape(-1) - expect[k].reshape(-1)).max()) for k in out)
    print(f"{len(state)} tensors loaded strictly into PyTorch; forward max |torch - grasp| = {worst:.3g}")
    sys.exit(0 if worst < 1e-4 else 1)


if __name__ == "__main__":
    main()
