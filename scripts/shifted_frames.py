#!/usr/bin/python3
"""Writes a Cornell-layout copy of a Cornell folder whose images are shifted off-centre (and zoomed).

Each image and its depth move by (dx, dy): |dx| in [100, 160] px sideways and |dy| in [60, 110] px
up or down, signs and sizes drawn from a seeded generator, edges replicated; the grasp labels move
with them (a rectangle that leaves the image is dropped). The frames a robot camera gives, with the
object not in the middle: `grasp eval --frame tiles|whole|center` on the copy measures the framing.
--zoom Z then scales each frame about its centre (Z > 1: objects larger, a closer camera), the
frame size kept; --no-shift zooms only.
Usage: scripts/shifted_frames.py SRC_CORNELL_DIR OUT_DIR [--seed 1] [--zoom Z] [--no-shift]
(Debian's python3-opencv)
"""
import argparse
import glob
import os
import random

import cv2
import numpy as np


def shift_labels(src, dst, m, width, height):
    with open(src) as f:
        rows = [line.split() for line in f if line.strip()]
    kept = []
    for k in range(0, len(rows) - len(rows) % 4, 4):
        pts = [(m[0, 0] * float(x) + m[0, 1] * float(y) + m[0, 2], m[1, 0] * float(x) + m[1, 1] * float(y) + m[1, 2])
               for x, y in rows[k:k + 4]]
        if all(0 <= x < width and 0 <= y < height for x, y in pts):
            kept.extend(pts)
    with open(dst, 'w') as f:
        for x, y in kept:
            f.write('%.2f %.2f\n' % (x, y))
    return len(kept) // 4


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument('src')
    ap.add_argument('out')
    ap.add_argument('--seed', type=int, default=1)
    ap.add_argument('--zoom', type=float, default=1.0)
    ap.add_argument('--no-shift', action='store_true')
    a = ap.parse_args()
    rng = random.Random(a.seed)
    images = sorted(glob.glob(os.path.join(a.src, '*', 'pcd*r.png')))
    for rgb_path in images:
        stem = rgb_path[:-len('r.png')]
        folder = os.path.join(a.out, os.path.basename(os.path.dirname(rgb_path)))
        os.makedirs(folder, exist_ok=True)
        dx = rng.choice([-1, 1]) * rng.randint(100, 160)
        dy = rng.choice([-1, 1]) * rng.randint(60, 110)
        rgb = cv2.imread(rgb_path, cv2.IMREAD_UNCHANGED)
        depth = cv2.imread(stem + 'd.tiff', cv2.IMREAD_UNCHANGED)
        h, w = rgb.shape[:2]
        if a.no_shift:
            dx = dy = 0
        z, cx, cy = a.zoom, w / 2.0, h / 2.0  # shift, then zoom by z about the centre
        m = np.float32([[z, 0, z * dx + (1 - z) * cx], [0, z, z * dy + (1 - z) * cy]])
        out_stem = os.path.join(folder, os.path.basename(stem))
        cv2.imwrite(out_stem + 'r.png', cv2.warpAffine(rgb, m, (w, h), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE))
        cv2.imwrite(out_stem + 'd.tiff', cv2.warpAffine(depth, m, (w, h), flags=cv2.INTER_NEAREST, borderMode=cv2.BORDER_REPLICATE))
        n = shift_labels(stem + 'cpos.txt', out_stem + 'cpos.txt', m, w, h)
        if os.path.exists(stem + 'cneg.txt'):
            shift_labels(stem + 'cneg.txt', out_stem + 'cneg.txt', m, w, h)
        print('%s: shifted by (%d, %d), zoom %g, %d positive rectangles kept' % (os.path.basename(stem), dx, dy, z, n))


if __name__ == '__main__':
    main()
