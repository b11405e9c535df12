# The examples run on shared Cornell data: examples/predict.py draws what Model.predict finds.
import subprocess
import sys

import cv2
import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGBD, SOURCE, cornell


def test_example_predict_draws_the_grasps(tmp_path):
    rgb, depth = cornell(129)
    out = tmp_path / "grasp.png"
    r = subprocess.run([sys.executable, str(SOURCE / "examples" / "predict.py"), str(MODEL_RGBD), str(rgb), "--depth",
                        str(depth), "--out", str(out), "--top-k", "2"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    grasps = ginnet.load(str(MODEL_RGBD)).predict(ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth)), 2)
    assert r.stdout.splitlines()[:len(grasps)] == [f"{i}: {g!r}" for i, g in enumerate(grasps, 1)]
    drawn, original = cv2.imread(str(out)), cv2.imread(str(rgb))
    assert drawn.shape == original.shape
    changed = np.argwhere((drawn != original).any(axis=2))
    assert len(changed) > 100
    x, y = grasps[0].center  # the drawing is around the best grasp
    assert np.min(np.hypot(changed[:, 1] - x, changed[:, 0] - y)) < 3


def test_example_robot_prints_the_joint_targets():
    rgb, depth = cornell(129)
    r = subprocess.run([sys.executable, str(SOURCE / "examples" / "robot.py"), str(MODEL_RGBD), str(rgb), str(depth)],
                       capture_output=True, text=True, cwd=SOURCE)
    assert r.returncode == 0, r.stderr
    arm = ginnet.robot.Robot(str(SOURCE / "configs" / "robots" / "baxter_left.yaml"))
    camera = ginnet.robot.Camera(str(SOURCE / "configs" / "cameras" / "realsense_d435_640x480_metres.yaml"))
    plan = ginnet.load(str(MODEL_RGBD)).predict_and_plan(ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth)), arm,
                                                         camera)["plan"]
    lines = r.stdout.splitlines()
    for name in ("pregrasp", "grasp"):
        line = next(x for x in lines if x.split()[0] == name and x.split()[1].startswith(arm.joint_names[0] + "="))
        printed = dict(kv.split("=") for kv in line.split()[1:])
        assert list(printed) == arm.joint_names
        for j in arm.joint_names:
            assert float(printed[j]) == pytest.approx(plan["targets"][name]["joints"][j], abs=1e-4)
