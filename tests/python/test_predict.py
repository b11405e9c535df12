# Model.predict against `grasp predict --json` on shared Cornell frames (same grasps within 1e-5), its
# inputs (numpy images, BGR, uint16 millimetres, RGB-only models), threads, and memory over 1,000 calls.
import math
import threading

import cv2
import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGB, MODEL_RGBD, cli_predict, cornell

IMAGES = [100, 129, 151]


def assert_same(grasps, cli):
    assert len(grasps) == len(cli) >= 1
    for g, c in zip(grasps, cli):
        assert g.center == pytest.approx(tuple(c["center_xy"]), abs=1e-5)
        assert g.angle == pytest.approx(c["angle_rad"], abs=1e-5)
        assert g.angle_deg == pytest.approx(c["angle_deg"], abs=1e-5)
        assert g.length == pytest.approx(c["opening_px"], abs=1e-5)
        assert g.width == pytest.approx(c["jaw_px"], abs=1e-5)
        assert g.quality == pytest.approx(c["quality"], abs=1e-5)
        assert np.allclose(g.corners()[:, ::-1], np.array(c["corners_rc"]), atol=1e-5, rtol=0)


@pytest.mark.parametrize("crop", ["tiles", "center"])
@pytest.mark.parametrize("n", IMAGES)
def test_predict_equals_cli(tmp_path, model_rgbd, n, crop):
    rgb, depth = cornell(n)
    cli = cli_predict(tmp_path, MODEL_RGBD, rgb, depth, "--crop", crop, "--top-k", "3")
    assert_same(model_rgbd.predict(ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth)), top_k=3, crop=crop), cli)


def test_predict_from_cv2_arrays_equals_cli(tmp_path, model_rgbd):
    # cv2.imread's BGR with bgr=True and its float32 depth: the same frame as the files the CLI reads.
    rgb, depth = cornell(129)
    cli = cli_predict(tmp_path, MODEL_RGBD, rgb, depth, "--top-k", "2", "--threshold", "0.1", "--min-distance", "10")
    bgr = cv2.imread(str(rgb), cv2.IMREAD_COLOR)
    d = cv2.imread(str(depth), cv2.IMREAD_UNCHANGED)
    assert d.dtype == np.float32
    assert_same(model_rgbd.predict(bgr, d, 2, bgr=True, threshold=0.1, min_distance=10), cli)
    # The same BGR array without bgr=True is another picture: other grasps (the flag is used).
    other = model_rgbd.predict(bgr, d, 2, threshold=0.1, min_distance=10)
    assert [(g.x, g.y, g.quality) for g in other] != [(c["center_xy"][0], c["center_xy"][1], c["quality"]) for c in cli]


def test_predict_uint16_millimetres_equals_cli(tmp_path, model_rgbd):
    rgb, depth = cornell(100)
    d = ginnet.read_depth(str(depth))
    mm = np.nan_to_num(np.round(d * 1000.0), nan=0.0).astype(np.uint16)
    png = tmp_path / "depth_mm.png"
    assert cv2.imwrite(str(png), mm)
    cli = cli_predict(tmp_path, MODEL_RGBD, rgb, png, "--crop", "center")
    assert_same(model_rgbd.predict(ginnet.read_rgb(str(rgb)), mm, crop="center"), cli)


def test_rgb_only_model_equals_cli(tmp_path, model_rgb):
    rgb, _ = cornell(151)
    assert model_rgb.input_channels == 3
    cli = cli_predict(tmp_path, MODEL_RGB, rgb, None, "--top-k", "2", "--crop", "whole")
    assert_same(model_rgb.predict(ginnet.read_rgb(str(rgb)), top_k=2, crop="whole"), cli)


def test_crop_at_point_and_scale_equal_cli(tmp_path, model_rgbd):
    rgb, depth = cornell(129)
    cli = cli_predict(tmp_path, MODEL_RGBD, rgb, depth, "--crop", "300,260", "--scale", "0.8", "--crop-size", "192")
    got = model_rgbd.predict(ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth)), crop="300,260", scale=0.8,
                             crop_size=192)
    assert_same(got, cli)


def test_grasp_fields_and_repr():
    g = ginnet.Grasp(x=10.0, y=20.0, angle=math.pi / 6, length=40.0, width=20.0, quality=0.5)
    assert g.center == (10.0, 20.0)
    assert g.angle_deg == pytest.approx(30.0)
    c = g.corners()
    assert c.shape == (4, 2) and c.dtype == np.float64
    assert c.mean(axis=0) == pytest.approx([10.0, 20.0])
    assert np.linalg.norm(c[1] - c[0]) == pytest.approx(40.0)  # opening
    assert np.linalg.norm(c[2] - c[1]) == pytest.approx(20.0)  # jaws
    # Along (cos t, -sin t) on screen: counter-clockwise with rows growing downwards.
    d = (c[1] - c[0]) / 40.0
    assert abs(d[0]) == pytest.approx(math.cos(math.pi / 6)) and abs(d[1]) == pytest.approx(math.sin(math.pi / 6))
    assert d[0] * d[1] < 0
    assert repr(g) == "Grasp(x=10.0, y=20.0, angle_deg=30.0, length=40.0, width=20.0, quality=0.500)"


def test_model_properties_and_info(model_rgbd):
    assert model_rgbd.arch == "ginnet" and model_rgbd.input_channels == 4
    assert "ginnet" in repr(model_rgbd) and "4 input channels" in repr(model_rgbd)
    info = model_rgbd.info()
    assert info["arch"] == "ginnet" and info["total_params"] > 0
    assert info["input_shape"][1] == 4
    assert info["checkpoint"]["model"]["arch"] == "ginnet"
    assert "ginnet" in model_rgbd.info(text=True)


def test_info_equals_cli(model_rgbd):
    import json
    from conftest import run_grasp
    cli = json.loads(run_grasp("info", "--checkpoint", MODEL_RGBD, "--json"))
    assert model_rgbd.info() == cli


def frame(n):
    rgb, depth = cornell(n)
    return ginnet.read_rgb(str(rgb)), ginnet.read_depth(str(depth))


def as_tuples(grasps):
    return [(g.x, g.y, g.angle, g.length, g.width, g.quality) for g in grasps]


def test_two_threads_predict_the_same_as_one_after_the_other(model_rgbd):
    frames = [frame(n) for n in IMAGES]
    other = ginnet.load(str(MODEL_RGBD))  # two models in parallel, and two threads on one model
    expected = [as_tuples(model_rgbd.predict(r, d, 3, crop="center")) for r, d in frames]
    results, errors = {}, []

    def work(name, model):
        try:
            results[name] = [[as_tuples(model.predict(r, d, 3, crop="center")) for r, d in frames] for _ in range(3)]
        except Exception as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(i, m)) for i, m in enumerate([model_rgbd, model_rgbd, other, other])]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for name in range(4):
        for run in results[name]:
            assert run == expected


def rss_bytes():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * 4096


def test_rss_bounded_over_1000_predicts(model_rgbd):
    # No shared data needed: a synthetic frame, one small centre crop per call.
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 255, size=(96, 128, 3), dtype=np.uint8)
    depth = (0.6 + 0.05 * rng.random((96, 128))).astype(np.float32)
    options = dict(crop="center", crop_size=64, threshold=0.0, min_distance=4)
    assert len(model_rgbd.predict(rgb, depth, 3, **options)) == 3  # grasps are made and dropped each call
    for _ in range(100):  # warm-up: the engine's block cache, numpy, the allocator
        model_rgbd.predict(rgb, depth, 3, **options)
    before = rss_bytes()
    for _ in range(1000):
        for g in model_rgbd.predict(rgb, depth, 3, **options):
            g.corners()
    growth = rss_bytes() - before
    # A leaked frame (36 KiB of RGB) per call would be 36 MB.
    assert growth < 8 * 1024 * 1024, f"RSS grew by {growth / 1e6:.1f} MB over 1000 predicts"


def test_the_gil_is_released_while_the_engine_works(model_rgbd):
    # While another thread predicts, this one keeps running: its longest pause is a fraction of one predict.
    import time
    rng = np.random.default_rng(6)
    rgb = rng.integers(0, 255, size=(480, 640, 3), dtype=np.uint8)
    depth = (0.6 + 0.05 * rng.random((480, 640))).astype(np.float32)
    t = time.perf_counter()
    model_rgbd.predict(rgb, depth)
    one = time.perf_counter() - t
    worker = threading.Thread(target=lambda: [model_rgbd.predict(rgb, depth) for _ in range(2)])
    worker.start()
    last, gap = time.perf_counter(), 0.0
    while worker.is_alive():
        now = time.perf_counter()
        gap, last = max(gap, now - last), now
    worker.join()
    assert gap < 0.25 * one, f"this thread stopped for {gap:.3f} s while one predict takes {one:.3f} s"
