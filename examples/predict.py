#!/usr/bin/env python3
"""An image and a checkpoint -> the best grasps drawn with OpenCV, written to a file.

    PYTHONPATH=build/python python3 examples/predict.py models/ginnet_cornell75.safetensors \
        ../shared/data/cornell/01/pcd0100r.png --depth ../shared/data/cornell/01/pcd0100d.tiff --out grasp.png
"""
import argparse

import cv2

import ginnet


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", help="model weights (safetensors, or a PyTorch file)")
    p.add_argument("rgb", help="colour image (PNG, JPEG...)")
    p.add_argument("--depth", help="depth image (float32 TIFF metres, 16-bit PNG mm); RGB-only models need none")
    p.add_argument("--out", required=True, help="the picture to write (PNG, JPEG...)")
    p.add_argument("--top-k", type=int, default=3, help="grasps to draw, strongest first")
    p.add_argument("--crop", default="tiles", help="tiles | whole | center | x,y")
    a = p.parse_args()

    model = ginnet.load(a.checkpoint)
    image = cv2.imread(a.rgb, cv2.IMREAD_COLOR)  # BGR
    if image is None:
        raise SystemExit(f"predict.py: cannot read {a.rgb}")
    depth = ginnet.read_depth(a.depth) if a.depth else None
    grasps = model.predict(image, depth, a.top_k, bgr=True, crop=a.crop)
    for rank, g in enumerate(grasps, 1):
        print(f"{rank}: {g!r}")
        colour = (0, 0, 255) if rank == 1 else (0, 200, 255)  # the best in red
        corners = g.corners().round().astype("int32")
        cv2.polylines(image, [corners], isClosed=True, color=colour, thickness=2)
        cv2.line(image, tuple(corners[0]), tuple(corners[1]), (255, 0, 0), 2)  # the gripper opening
        cv2.circle(image, (round(g.x), round(g.y)), 3, colour, -1)
    if not grasps:
        print("no grasp above the quality threshold")
    if not cv2.imwrite(a.out, image):
        raise SystemExit(f"predict.py: cannot write {a.out}")
    print(f"wrote {a.out}")


if __name__ == "__main__":
    main()
