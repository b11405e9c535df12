# The examples run on shared Cornell data: examples/predict.py draws what Model.predict finds.
import subprocess
import sys

import cv2
import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGBD, SOURCE, cornell, shared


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


def test_example_few_labels_trains_evaluates_and_plots(tmp_path):
    root = shared("data/cornell/01/pcd0100r.png").parents[1]
    out = tmp_path / "run"
    r = subprocess.run([sys.executable, str(SOURCE / "examples" / "few_labels.py"), "--data", str(root), "--fraction",
                        "0.1", "--epochs", "2", "--set", "train.steps_per_epoch=2", "--set", "model.channel_size=8",
                        "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].startswith("epoch 1/2: loss ") and lines[1].startswith("epoch 2/2: loss ")
    # 10 % of fold 1's 60 training images are labelled; the 15 others are tested
    assert (out / "split.txt").read_text().splitlines()[0] == "# split fold:1/5:1: 75 images, 6 train, 15 test, 6 labelled"
    test = next(x for x in lines if x.startswith("test (fold 1/5): "))
    result = ginnet.evaluate(ginnet.load(str(out / "checkpoints" / "best.safetensors")), ginnet.Dataset(str(root)),
                             "fold:1/5:1")
    assert test == f"test (fold 1/5): {result['correct']}/{result['images']} = {100 * result['accuracy']:.1f} %"
    assert result["images"] == 15
    assert cv2.imread(str(out / "loss.png")) is not None
