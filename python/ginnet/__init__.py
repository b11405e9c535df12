"""ginnet: the ginnet.cpp grasp engine from Python and numpy.

The same C++ code as the `grasp` command line, built as the extension ``ginnet._ginnet``::

    import cv2, ginnet
    model = ginnet.load("models/ginnet_cornell75.safetensors")
    rgb, depth = ginnet.read_rgb("pcd0100r.png"), ginnet.read_depth("pcd0100d.tiff")
    best = model.predict(rgb, depth)[0]          # a ginnet.Grasp in full-image pixels
    print(best.center, best.angle_deg, best.length, best.corners())
    arm = ginnet.robot.Robot("configs/robots/baxter_left.yaml")
    camera = ginnet.robot.Camera("configs/cameras/realsense_d435_640x480_metres.yaml")
    print(ginnet.plan(best, depth, camera, arm)["targets"]["grasp"]["joints"])  # as `grasp plan --json`
    print(ginnet.evaluate(model, ginnet.Dataset("../shared/data/cornell"), "fold:1/5")["accuracy"])  # grasp eval
    ginnet.train("configs/ginnet_cornell.yaml", "runs/mine", {"train.epochs": 5},
                 on_epoch=lambda m: print(m["epoch"], m["loss"]))  # grasp train, a callback per epoch

Errors are the engine's one-line messages: ValueError for unusable input (a wrong dtype or shape names
the expected one), FileNotFoundError for a missing file, RuntimeError when valid work fails.
"""
from ._ginnet import (Camera, Dataset, Grasp, Model, Robot, __version__, evaluate, load, plan, read_depth, read_rgb,
                      shared_dir, train)
from . import robot

__all__ = ["Camera", "Dataset", "Grasp", "Model", "Robot", "__version__", "evaluate", "load", "plan", "read_depth",
           "read_rgb", "robot", "shared_dir", "train"]
