#!/usr/bin/env python3
"""GI-NNet training step (batch 8) and inference (batch 1) in PyTorch, for scripts/bench_compare.sh.

The model is written here from ../shared/reference/REFERENCE.md section 1 (the authors' GI-NNet:
592,300 parameters for RGB-D at channel size 32); the step is the same as `grasp bench`'s:
forward, the sum of four smooth-L1 terms, backward, Adam (lr 1e-3). Prints one JSON object.
"""
import argparse
import json
import resource
import statistics
import time

import torch
from torch import nn
import torch.nn.functional as F


class Inception(nn.Module):
    def __init__(self, c=128):
        super().__init__()
        self.conv_cat1 = nn.Conv2d(c, 36, 1)
        self.conv_cat2pre = nn.Conv2d(c, 32, 1)
        self.conv_cat2 = nn.Conv2d(32, 68, 3, padding=1)
        self.conv_cat3pre = nn.Conv2d(c, 8, 1)
        self.conv_cat3 = nn.Conv2d(8, 16, 5, padding=2)
        self.conv_cat4 = nn.Conv2d(c, 8, 1)
        self.pool = nn.MaxPool2d(3, 1, 1)

    def forward(self, x):
        b1 = F.relu(self.conv_cat1(x))
        b2 = F.relu(self.conv_cat2(F.relu(self.conv_cat2pre(x))))
        b3 = F.relu(self.conv_cat3(F.relu(self.conv_cat3pre(x))))
        b4 = F.relu(self.conv_cat4(self.pool(x)))
        return F.relu(torch.cat([b1, b2, b3, b4], 1) + x)


class GINNet(nn.Module):
    """GI-NNet with the authors' parameter names (so their state dict loads)."""

    def __init__(self, c_in=4, cs=32, prob=0.1):
        super().__init__()
        self.conv1, self.bn1 = nn.Conv2d(c_in, cs, 9, 1, 4), nn.BatchNorm2d(cs)
        self.conv2, self.bn2 = nn.Conv2d(cs, 2 * cs, 4, 2, 1), nn.BatchNorm2d(2 * cs)
        self.conv3, self.bn3 = nn.Conv2d(2 * cs, 4 * cs, 4, 2, 1), nn.BatchNorm2d(4 * cs)
        for i in range(1, 6):
            setattr(self, f"inception{i}", Inception(4 * cs))
            setattr(self, f"bni{i}", nn.BatchNorm2d(4 * cs))
        self.drop1, self.drop2, self.drop3 = nn.Dropout(0.3), nn.Dropout(0.3), nn.Dropout(0.5)
        self.conv4, self.bn4 = nn.ConvTranspose2d(4 * cs, 2 * cs, 4, 2, 1, 1), nn.BatchNorm2d(2 * cs)
        self.conv5, self.bn5 = nn.ConvTranspose2d(2 * cs, cs, 4, 2, 2, 1), nn.BatchNorm2d(cs)
        self.conv6 = nn.ConvTranspose2d(cs, cs, 9, 1, 4)
        self.pos_output, self.cos_output = nn.Conv2d(cs, 1, 2), nn.Conv2d(cs, 1, 2)
        self.sin_output, self.width_output = nn.Conv2d(cs, 1, 2), nn.Conv2d(cs, 1, 2)
        self.head_drop = nn.ModuleList([nn.Dropout(prob) for _ in range(4)])

    def forward(self, x):
        x = F.relu(self.bn1(self.conv1(x)))
        x = F.relu(self.bn2(self.conv2(x)))
        x = F.relu(self.bn3(self.conv3(x)))
        x = self.drop1(x)
        for i in range(1, 6):
            x = getattr(self, f"bni{i}")(getattr(self, f"inception{i}")(x))
            if i == 3:
                x = self.drop2(x)
        x = self.drop3(x)
        x = F.relu(self.bn4(self.conv4(x)))
        x = F.relu(self.bn5(self.conv5(x)))
        x = self.conv6(x)
        heads = (self.pos_output, self.cos_output, self.sin_output, self.width_output)
        pos, cos, sin, width = (h(d(x)) for h, d in zip(heads, self.head_drop))
        return torch.sigmoid(pos), torch.tanh(cos), torch.tanh(sin), width


def timed(fn, warmup, repeats):
    for _ in range(warmup):
        fn()
    out = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--size", type=int, default=224)
    ap.add_argument("--warmup", type=int, default=1)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    model = GINNet()
    params = sum(p.numel() for p in model.parameters())
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    x = torch.randn(a.batch, 4, a.size, a.size)
    t = torch.cat([torch.rand(a.batch, 1, a.size, a.size), torch.rand(a.batch, 2, a.size, a.size) * 2 - 1,
                   torch.rand(a.batch, 1, a.size, a.size)], 1)

    def step():
        out = model(x)
        loss = sum(F.smooth_l1_loss(o, t[:, i:i + 1]) for i, o in enumerate(out))
        opt.zero_grad()
        loss.backward()
        opt.step()

    model.train()
    train = timed(step, a.warmup, a.repeats)
    train_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB -> MiB
    model.eval()
    x1 = torch.randn(1, 4, a.size, a.size)

    def infer():
        with torch.no_grad():
            model(x1)

    infer_s = timed(infer, a.warmup, max(a.repeats, 5))
    print(json.dumps({
        "torch_version": torch.__version__, "threads": torch.get_num_threads(), "params": params,
        "ginnet_train_step_s": statistics.median(train), "ginnet_train_runs_s": train,
        "ginnet_train_peak_rss_mb": train_rss, "ginnet_infer_ms": 1e3 * statistics.median(infer_s),
        "ginnet_infer_runs_ms": [1e3 * s for s in infer_s]}))


if __name__ == "__main__":
    main()
