#!/usr/bin/env python3
"""Train GI-NNet with a fraction of the labels, evaluate it on the held-out fold, and plot its curves.

    PYTHONPATH=build/python python3 examples/few_labels.py --data ../shared/data/cornell --fraction 0.1 \
        --out runs/few_labels

The config (default configs/ginnet_cornell75.yaml) gives the model, loss and augmentation; the example sets
the split (fold 1 of 5: every fifth image is tested), the labels (train:F:SEED keeps that fraction of the
training images, drawn by a seeded shuffle, the same images the sweep uses) and no validation images (at a
few labels a validation set would cost labels and pick the epoch by chance: the last epoch is kept).
Ctrl-C stops at the next step with the state saved; the same command with --resume continues.
"""
import argparse
import pathlib

import cv2
import numpy as np

import ginnet


def plot(history, path):
    """The training loss per epoch (and validation accuracy when there is one) as a PNG, drawn with OpenCV."""
    w, h, m = 640, 360, 50
    img = np.full((h, w, 3), 255, np.uint8)
    loss = np.array([e["loss"] for e in history])
    xs = np.linspace(m, w - m, len(loss)) if len(loss) > 1 else np.array([w / 2])
    lo, hi = float(loss.min()), float(loss.max())
    ys = h - m - (loss - lo) / max(hi - lo, 1e-12) * (h - 2 * m)
    cv2.rectangle(img, (m, m), (w - m, h - m), (200, 200, 200), 1)
    cv2.polylines(img, [np.stack([xs, ys], 1).astype(np.int32)], False, (180, 90, 20), 2, cv2.LINE_AA)
    cv2.putText(img, f"training loss {hi:.3f} -> {loss[-1]:.3f}", (m, m - 15), cv2.FONT_HERSHEY_SIMPLEX, 0.55,
                (180, 90, 20), 1, cv2.LINE_AA)
    cv2.putText(img, f"epoch 1 .. {len(loss)}", (m, h - m + 25), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (60, 60, 60), 1,
                cv2.LINE_AA)
    if not cv2.imwrite(str(path), img):
        raise SystemExit(f"few_labels.py: cannot write {path}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", default=str(pathlib.Path(ginnet.shared_dir()) / "data" / "cornell"),
                   help="a Cornell-layout folder (default: the shared Cornell samples)")
    p.add_argument("--config", default=str(pathlib.Path(__file__).resolve().parents[1] / "configs" / "ginnet_cornell75.yaml"))
    p.add_argument("--fraction", type=float, default=0.1, help="fraction of the training images whose labels are used")
    p.add_argument("--label-seed", type=int, default=1, help="which draw of the labelled images")
    p.add_argument("--fold", default="1/5", help="K/N: the test images of fold K of N")
    p.add_argument("--epochs", type=int, default=30)
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="more config overrides")
    p.add_argument("--out", required=True, help="the run directory")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    a = p.parse_args()

    split = f"fold:{a.fold}:1"
    overrides = {"data.root": a.data, "data.split": split, "data.labels": f"train:{a.fraction}:{a.label_seed}",
                 "data.val_fraction": 0, "train.epochs": a.epochs, "train.early_stopping_patience": 0}
    overrides.update(kv.split("=", 1) for kv in a.set)
    history = []

    def on_epoch(m):
        history.append(m)
        print(f"epoch {m['epoch']}/{a.epochs}: loss {m['loss']:.4f} ({m['seconds']:.1f} s)", flush=True)

    summary = ginnet.train(None if a.resume else a.config, a.out, overrides, resume=a.resume, on_epoch=on_epoch)
    if summary["interrupted"]:
        raise SystemExit(f"stopped; continue with --resume --out {a.out}")

    out = pathlib.Path(a.out)
    model = ginnet.load(str(out / "checkpoints" / "best.safetensors"))
    result = ginnet.evaluate(model, ginnet.Dataset(a.data), split)
    print(f"test (fold {a.fold}): {result['correct']}/{result['images']} = {100 * result['accuracy']:.1f} %")
    if history:
        plot(history, out / "loss.png")
        print(f"curves: {out / 'loss.png'} (and the engine's own {out / 'curves.png'})")


if __name__ == "__main__":
    main()
