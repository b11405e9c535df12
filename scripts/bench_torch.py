#!/usr/bin/env python3
"""GI-NNet and RGI-NNet training steps (batch 8) and GI-NNet inference (batch 1) in PyTorch, for
scripts/bench_compare.sh.

The models are written here from ../shared/reference/REFERENCE.md: section 1 (the authors' GI-NNet:
592,300 parameters for RGB-D at channel size 32) and section 3 (RGI-NNet: the VQ-VAE encoder,
pre-VQ conv and EMA codebook frozen, the decoder and a 3-channel GI-NNet trained; 879,695
trainable parameters). The steps are the same as `grasp bench`'s: forward, the sum of four
smooth-L1 terms, backward, Adam (lr 1e-3) over the trainable parameters. Prints one JSON object.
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


class Residual(nn.Module):
    def __init__(self, c, r):
        super().__init__()
        self._block = nn.Sequential(nn.ReLU(), nn.Conv2d(c, r, 3, 1, 1, bias=False), nn.ReLU(),
                                    nn.Conv2d(r, c, 1, bias=False))

    def forward(self, x):
        return x + self._block(x)


class ResidualStack(nn.Module):
    def __init__(self, c, r, n):
        super().__init__()
        self._layers = nn.ModuleList([Residual(c, r) for _ in range(n)])

    def forward(self, x):
        for layer in self._layers:
            x = layer(x)
        return F.relu(x)


class RGINNet(nn.Module):
    """VQ-VAE (hiddens 128, residual hiddens 32, 2 residual layers, D 64, N 512) -> GI-NNet(3)."""

    def __init__(self, h=128, r=32, layers=2, d=64, k=512):
        super().__init__()
        self.enc = nn.Sequential(nn.Conv2d(3, h // 2, 4, 2, 1), nn.ReLU(), nn.Conv2d(h // 2, h, 4, 2, 1), nn.ReLU(),
                                 nn.Conv2d(h, h, 3, 1, 1), ResidualStack(h, r, layers), nn.Conv2d(h, d, 1))
        self.register_buffer("codebook", torch.randn(k, d))
        self.dec = nn.Sequential(nn.Conv2d(d, h, 3, 1, 1), ResidualStack(h, r, layers),
                                 nn.ConvTranspose2d(h, h // 2, 4, 2, 1), nn.ReLU(), nn.ConvTranspose2d(h // 2, 3, 4, 2, 1))
        for p in self.enc.parameters():
            p.requires_grad_(False)
        self.ginnet = GINNet(c_in=3)

    def forward(self, x):
        self.enc.eval()
        with torch.no_grad():
            z = self.enc(x)                                   # [N, D, H/4, W/4]
            flat = z.permute(0, 2, 3, 1).reshape(-1, z.shape[1])
            dist = (flat ** 2).sum(1, keepdim=True) - 2 * flat @ self.codebook.t() + (self.codebook ** 2).sum(1)
            q = self.codebook[dist.argmin(1)].reshape(z.shape[0], z.shape[2], z.shape[3], -1).permute(0, 3, 1, 2)
        return self.ginnet(self.dec(q.contiguous()))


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
    ap.add_argument("--rginnet", action="store_true", help="also time the RGI-NNet training step")
    a = ap.parse_args()
    torch.set_num_threads(a.threads)
    torch.manual_seed(0)
    t = torch.cat([torch.rand(a.batch, 1, a.size, a.size), torch.rand(a.batch, 2, a.size, a.size) * 2 - 1,
                   torch.rand(a.batch, 1, a.size, a.size)], 1)

    def train_steps(model, channels):
        trainable = [p for p in model.parameters() if p.requires_grad]
        opt = torch.optim.Adam(trainable, lr=1e-3)
        x = torch.randn(a.batch, channels, a.size, a.size)

        def step():
            out = model(x)
            loss = sum(F.smooth_l1_loss(o, t[:, i:i + 1]) for i, o in enumerate(out))
            opt.zero_grad()
            loss.backward()
            opt.step()

        model.train()
        return sum(p.numel() for p in trainable), timed(step, a.warmup, a.repeats)

    model = GINNet()
    params, train = train_steps(model, 4)
    train_rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB -> MiB
    extra = {}
    if a.rginnet:
        rg_params, rg_train = train_steps(RGINNet(), 3)
        extra = {"rginnet_params": rg_params, "rginnet_train_step_s": statistics.median(rg_train),
                 "rginnet_train_runs_s": rg_train}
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
        "ginnet_infer_runs_ms": [1e3 * s for s in infer_s], **extra}))


if __name__ == "__main__":
    main()
