# ginnet.robot: Robot.fk / Robot.ik against `grasp fk` / `grasp ik`, and ginnet.plan against `grasp plan --json`
# for a grasp Model.predict found on a shared Cornell frame; bad input named.
import json
import math
import subprocess

import numpy as np
import pytest

import ginnet
from conftest import GRASP, MODEL_RGBD, SOURCE, cornell, run_grasp

ROBOT = str(SOURCE / "configs" / "robots" / "baxter_left.yaml")
CAMERA = str(SOURCE / "configs" / "cameras" / "realsense_d435_640x480_metres.yaml")
Q = np.array([0.0, -0.55, 0.0, 0.75, 0.0, 1.26, 0.0])


def rotation_of(q_xyzw):
    x, y, z, w = q_xyzw
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def assert_close(a, b, path="", tol=1e-6):
    """Recursive comparison of two JSON values: numbers within tol, the rest equal; timings skipped."""
    if isinstance(a, dict):
        assert isinstance(b, dict) and a.keys() == b.keys(), path
        for k in a:
            if k != "time_ms":
                assert_close(a[k], b[k], f"{path}.{k}", tol)
    elif isinstance(a, list):
        assert isinstance(b, list) and len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_close(x, y, f"{path}[{i}]", tol)
    elif isinstance(a, float) or isinstance(b, float):
        assert a == pytest.approx(b, abs=tol), path
    else:
        assert a == b, path


def test_robot_fields():
    r = ginnet.robot.Robot(ROBOT)
    assert r.dof == 7 and r.joint_names[0] == "left_s0" and r.name == "baxter_left"
    assert (r.lower < r.upper).all() and ((r.lower <= r.neutral) & (r.neutral <= r.upper)).all()
    assert "baxter_left" in repr(r)
    c = ginnet.robot.Camera(CAMERA)
    assert (c.width, c.height) == (640, 480) and c.T_base_camera.shape == (4, 4)


def test_fk_equals_cli():
    cli = json.loads(run_grasp("fk", "--robot", ROBOT, "--q", ",".join(map(repr, Q)), "--json"))
    T = ginnet.robot.Robot(ROBOT).fk(Q)
    assert T.shape == (4, 4) and np.allclose(T[3], [0, 0, 0, 1])
    assert np.allclose(T[:3, 3], cli["position"], atol=1e-12)
    assert np.allclose(T[:3, :3], rotation_of(cli["quaternion_xyzw"]), atol=1e-9)


def test_ik_reaches_an_fk_pose_and_equals_cli():
    r = ginnet.robot.Robot(ROBOT)
    target = r.fk(Q)
    out = r.ik(target)
    assert out["success"] and out["position_error_m"] <= 1e-5
    assert np.allclose(r.fk(out["q"]), target, atol=1e-4)
    p = target[:3, 3]
    cli = json.loads(run_grasp("fk", "--robot", ROBOT, "--q", ",".join(map(repr, Q)), "--json"))
    pose = ",".join(map(repr, [*p, *cli["quaternion_xyzw"]]))
    cli_ik = json.loads(run_grasp("ik", "--robot", ROBOT, "--pose", pose, "--json"))
    assert cli_ik["success"]
    assert np.allclose(out["q"], [cli_ik["joints"][n] for n in r.joint_names], atol=1e-6)


def test_ik_of_an_unreachable_pose_stays_within_the_limits():
    r = ginnet.robot.Robot(ROBOT)
    far = np.eye(4)
    far[:3, 3] = [5.0, 0.0, 0.0]
    out = r.ik(far, budget_ms=2.0)
    assert not out["success"] and out["position_error_m"] > 1.0
    assert ((r.lower <= out["q"]) & (out["q"] <= r.upper)).all()


def test_plan_equals_cli_for_a_predicted_grasp(tmp_path):
    rgb, depth = cornell(129)
    d = ginnet.read_depth(str(depth))
    g = ginnet.load(str(MODEL_RGBD)).predict(ginnet.read_rgb(str(rgb)), d)[0]
    got = ginnet.plan(g, d, ginnet.robot.Camera(CAMERA), ginnet.robot.Robot(ROBOT))
    out = tmp_path / "plan.json"
    run_grasp("plan", "--robot", ROBOT, "--camera", CAMERA, "--depth", depth, "--json", out, "--grasp",
              ",".join(map(repr, [g.x, g.y, g.angle_deg, g.length])))
    cli = json.loads(out.read_text())
    assert got["status"] == cli["status"] and got["targets"]["grasp"]["joints"] is not None
    assert_close(got, cli)


def test_plan_refusal_is_a_status():
    d = np.full((480, 640), np.nan, np.float32)  # no valid depth anywhere
    got = ginnet.plan(ginnet.Grasp(x=320, y=240, angle=0.0, length=30.0), d, ginnet.robot.Camera(CAMERA),
                      ginnet.robot.Robot(ROBOT))
    assert got["success"] is False and got["status"] == "invalid_depth" and got["reason"]


def test_bad_robot_input_is_named(tmp_path):
    with pytest.raises(FileNotFoundError, match="Robot: expected an existing file"):
        ginnet.robot.Robot(str(tmp_path / "arm.yaml"))
    with pytest.raises(FileNotFoundError, match="Camera: expected an existing file"):
        ginnet.robot.Camera(str(tmp_path / "cam.yaml"))
    bad = tmp_path / "arm.yaml"
    bad.write_text("name: x\n")
    with pytest.raises(ValueError, match="arm.yaml"):
        ginnet.robot.Robot(str(bad))
    r = ginnet.robot.Robot(ROBOT)
    with pytest.raises(ValueError, match=r"q: expected 7 joint values \(rad\) in the order \[left_s0"):
        r.fk(Q[:6])
    with pytest.raises(ValueError, match="pose: expected a 4 x 4 homogeneous transform"):
        r.ik(np.eye(3))
    with pytest.raises(ValueError, match="depth: expected an H x W float32, float64 or uint16 array"):
        ginnet.plan(ginnet.Grasp(x=1, y=1, angle=0.0, length=1.0), np.zeros((480, 640), np.int32),
                    ginnet.robot.Camera(CAMERA), r)
    with pytest.raises(ValueError):  # the camera's image size
        ginnet.plan(ginnet.Grasp(x=1, y=1, angle=math.pi, length=1.0), np.zeros((48, 64), np.float32),
                    ginnet.robot.Camera(CAMERA), r)


def grasp_close(g, c):
    assert g.center == pytest.approx(tuple(c["center_xy"]), abs=1e-5)
    assert g.angle == pytest.approx(c["angle_rad"], abs=1e-5) and g.length == pytest.approx(c["opening_px"], abs=1e-5)
    assert g.quality == pytest.approx(c["quality"], abs=1e-5)


@pytest.mark.parametrize("n,candidates", [(129, 5), (100, 2)])
def test_predict_and_plan_equals_cli(tmp_path, n, candidates):
    rgb, depth = cornell(n)
    out = tmp_path / "predict.json"
    r = subprocess.run([GRASP, "predict", "--checkpoint", str(MODEL_RGBD), "--rgb", str(rgb), "--depth", str(depth),
                        "--robot", ROBOT, "--camera", CAMERA, "--candidates", str(candidates), "--top-k", "2",
                        "--json", str(out)], capture_output=True, text=True)
    assert r.returncode in (0, 3), r.stderr  # 3: no candidate executable (the JSON says so too)
    cli = json.loads(out.read_text())
    model = ginnet.load(str(MODEL_RGBD))
    got = model.predict_and_plan(ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth)), ginnet.robot.Robot(ROBOT),
                                 ginnet.robot.Camera(CAMERA), candidates=candidates, top_k=2)
    assert len(got["grasps"]) == len(cli["grasps"])
    for g, c in zip(got["grasps"], cli["grasps"]):
        grasp_close(g, c)
    assert got["plan_rank"] == cli["plan_rank"]
    assert_close(got["plan"], cli["plan"])
    assert [(f["rank"], f["status"], f["reason"]) for f in got["refused"]] == \
        [(f["rank"], f["status"], f["reason"]) for f in cli["refused"]]
    for f, c in zip(got["refused"], cli["refused"]):
        grasp_close(f["grasp"], c["grasp"])
    if got["plan_rank"]:
        assert got["planned_grasp"].quality <= got["grasps"][0].quality


def test_predict_and_plan_on_uint16_millimetres_equals_cli(tmp_path):
    # A RealSense-style frame: 16-bit millimetres, which the network reads as metres and the planner unchanged
    # times the camera's depth_scale (0.001).
    import cv2
    rgb, depth = cornell(129)
    mm = np.nan_to_num(np.round(ginnet.read_depth(str(depth)) * 1000.0), nan=0.0).astype(np.uint16)
    png = tmp_path / "depth_mm.png"
    assert cv2.imwrite(str(png), mm)
    camera = str(SOURCE / "configs" / "cameras" / "realsense_d435_640x480.yaml")
    out = tmp_path / "predict.json"
    r = subprocess.run([GRASP, "predict", "--checkpoint", str(MODEL_RGBD), "--rgb", str(rgb), "--depth", str(png),
                        "--robot", ROBOT, "--camera", camera, "--json", str(out)], capture_output=True, text=True)
    assert r.returncode in (0, 3), r.stderr
    cli = json.loads(out.read_text())
    got = ginnet.load(str(MODEL_RGBD)).predict_and_plan(ginnet.read_rgb(str(rgb)), mm, ginnet.robot.Robot(ROBOT),
                                                        ginnet.robot.Camera(camera))
    assert got["plan_rank"] == cli["plan_rank"] == 1
    assert_close(got["plan"], cli["plan"])
