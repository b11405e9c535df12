#!/usr/bin/env python3
"""A copy of a Cornell-layout folder whose depth images have their table plane taken out.

For each pcdNNNNd.tiff: a least-squares plane over the valid pixels (depth > 0), refitted twice
without the pixels more than 2 cm off it (the objects), is subtracted and its value at the image
centre added back, so that the table is flat at its central distance. Every other file is linked.
It measures how much of a model's error on real images is the table's tilt in the depth
(docs/few_labels.md, synthetic pretraining). Usage: scripts/flatten_table_depth.py SRC DST
(SRC: a folder of pcdNNNN* files or of such folders; DST is created with the same layout).
"""
import os
import sys

import cv2
import numpy as np


def flatten(depth):
    h, w = depth.shape
    rr, cc = np.mgrid[0:h, 0:w]
    keep = depth > 0
    if keep.sum() < 3:
        return depth
    for _ in range(3):
        a = np.stack([rr[keep], cc[keep], np.ones(keep.sum())], 1)
        coef, *_ = np.linalg.lstsq(a, depth[keep], rcond=None)
        plane = coef[0] * rr + coef[1] * cc + coef[2]
        keep = (depth > 0) & (np.abs(depth - plane) < 0.02)
    return np.where(depth > 0, depth - plane + plane[h // 2, w // 2], 0).astype(np.float32)


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, dst = (os.path.abspath(p) for p in sys.argv[1:])
    n = 0
    for folder, _, files in os.walk(src):
        out = os.path.join(dst, os.path.relpath(folder, src))
        os.makedirs(out, exist_ok=True)
        for f in sorted(files):
            target = os.path.join(out, f)
            if f.startswith('pcd') and f.endswith('d.tiff'):
                depth = cv2.imread(os.path.join(folder, f), cv2.IMREAD_UNCHANGED)
                if depth is None:
                    sys.exit(f"{os.path.join(folder, f)}: not a readable depth image")
                cv2.imwrite(target, flatten(depth.astype(np.float64)))
                n += 1
            elif not os.path.lexists(target):
                os.symlink(os.path.join(folder, f), target)
    print(f"flatten_table_depth: {n} depth images flattened into {dst}")


if __name__ == '__main__':
    main()
