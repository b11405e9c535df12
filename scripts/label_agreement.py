#!/usr/bin/env python3
# How many of folder A's rectangles (e.g. `grasp pseudo-label` output) the rectangle metric accepts
# against folder B's (the real labels): IoU > 25 % and angle < 30 degrees with any of B's positives.
#   /usr/bin/python3 scripts/label_agreement.py PSEUDO_DIR LABEL_DIR [--ids pcd0100,pcd0101,...]
# Prints the images compared, how many have their first rectangle accepted (a pseudo-label folder lists
# the model's best grasp first) and how many of all their rectangles are.
import argparse, glob, math, os
import cv2
import numpy as np


def rects(path):
    v = [list(map(float, line.split())) for line in open(path) if line.strip()]
    out = [np.array(v[i:i + 4], dtype=np.float32) for i in range(0, len(v) - 3, 4)]
    return [r for r in out if np.isfinite(r).all()]


def angle(r):
    d = r[1] - r[0]
    return math.atan2(d[1], d[0])


def iou(a, b):
    ra, rb = cv2.minAreaRect(a), cv2.minAreaRect(b)
    _, inter = cv2.rotatedRectangleIntersection(ra, rb)
    if inter is None:
        return 0.0
    i = cv2.contourArea(inter)
    return i / (cv2.contourArea(a) + cv2.contourArea(b) - i)


def accepted(r, truth):
    for t in truth:
        d = abs((angle(r) - angle(t) + math.pi / 2) % math.pi - math.pi / 2)
        if d < math.radians(30) and iou(r, t) > 0.25:
            return True
    return False


ap = argparse.ArgumentParser()
ap.add_argument("a")
ap.add_argument("b")
ap.add_argument("--ids", default="")
args = ap.parse_args()
ids = set(args.ids.split(",")) if args.ids else None
images = first = every = total = 0
for f in sorted(glob.glob(os.path.join(args.a, "**", "pcd*cpos.txt"), recursive=True)):
    name = os.path.basename(f)[:-len("cpos.txt")]
    if ids is not None and name not in ids:
        continue
    truth_file = glob.glob(os.path.join(args.b, "**", name + "cpos.txt"), recursive=True)
    if not truth_file:
        raise SystemExit(f"{name}: no {name}cpos.txt under {args.b}")
    mine, truth = rects(f), rects(truth_file[0])
    if not mine:
        continue
    images += 1
    first += accepted(mine[0], truth)
    every += sum(accepted(r, truth) for r in mine)
    total += len(mine)
print(f"{images} images: first rectangle accepted on {first}; {every} of their {total} rectangles accepted")
