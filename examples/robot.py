#!/usr/bin/env python3
"""An RGB-D frame -> the best grasp Baxter's left arm can execute and its joint targets (radians).

    PYTHONPATH=build/python python3 examples/robot.py models/ginnet_cornell75.safetensors \
        ../shared/data/cornell/01/pcd0129r.png ../shared/data/cornell/01/pcd0129d.tiff
"""
import argparse
import sys

import ginnet


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("checkpoint", help="an RGB-D grasp model (safetensors, or a PyTorch file)")
    p.add_argument("rgb", help="colour image")
    p.add_argument("depth", help="depth image, in the camera YAML's depth units (Cornell: float32 TIFF metres)")
    p.add_argument("--robot", default="configs/robots/baxter_left.yaml", help="robot YAML")
    p.add_argument("--camera", default="configs/cameras/realsense_d435_640x480_metres.yaml", help="camera YAML")
    p.add_argument("--candidates", type=int, default=5, help="grasps tried, strongest first")
    a = p.parse_args()

    model = ginnet.load(a.checkpoint)
    arm, camera = ginnet.robot.Robot(a.robot), ginnet.robot.Camera(a.camera)
    r = model.predict_and_plan(ginnet.read_rgb(a.rgb), ginnet.read_depth(a.depth), arm, camera,
                               candidates=a.candidates)
    for f in r["refused"]:
        print(f"refused grasp {f['rank']} ({f['grasp']!r}): {f['status']}: {f['reason']}")
    if r["plan_rank"] is None:
        print("no executable grasp" if r["plan"] else "no grasp detected")
        return 3  # as grasp predict --robot: the target cannot be reached
    g, plan = r["planned_grasp"], r["plan"]
    print(f"grasp {r['plan_rank']}: {g!r}, opening {plan['gripper_opening_m'] * 100:.1f} cm at {plan['depth_m']:.3f} m")
    for name in ("pregrasp", "grasp"):
        joints = plan["targets"][name]["joints"]
        print(f"{name:8} " + " ".join(f"{j}={joints[j]:.4f}" for j in arm.joint_names))
    return 0


if __name__ == "__main__":
    sys.exit(main())
