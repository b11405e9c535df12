# ginnet.Dataset (samples as arrays) and ginnet.evaluate against `grasp eval --json` (the same per-image
# decisions) on the shared Cornell images.
import json

import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGB, MODEL_RGBD, run_grasp, shared


@pytest.fixture(scope="module")
def cornell_root():
    return shared("data/cornell/01/pcd0100r.png").parent.parent


@pytest.fixture(scope="module")
def dataset(cornell_root):
    return ginnet.Dataset(str(cornell_root))


def test_samples_as_arrays(dataset):
    assert len(dataset) == 75 and dataset.name == "cornell" and dataset.ids[0] == "pcd0100"
    s = dataset[0]
    assert s["id"] == "pcd0100" and s["input"].shape == (4, 224, 224) and s["input"].dtype == np.float32
    assert sorted(s["target"]) == ["cos", "pos", "sin", "width"]
    assert all(t.shape == (224, 224) and t.dtype == np.float32 for t in s["target"].values())
    assert not s["input"].flags.owndata and s["input"].base is not None  # a view of the sample's buffer
    assert s["rgb"].shape == (224, 224, 3) and s["rgb"].dtype == np.uint8
    depth = s["input"][0]
    assert np.isfinite(s["input"]).all() and depth.min() >= -1 and depth.max() <= 1
    pos = s["target"]["pos"]
    assert set(np.unique(pos)) <= {0.0, 1.0} and pos.sum() > 0
    # Every GT centre (crop pixels) is inside a positive region of the pos map.
    for r in s["rects"]:
        x, y = r.mean(axis=0)
        assert pos[int(round(y)), int(round(x))] == 1.0
    last = dataset[-1]
    assert last["id"] == dataset.ids[-1] == dataset["pcd0174"]["id"]
    assert np.array_equal(dataset["pcd0100"]["input"], s["input"])
    with pytest.raises(IndexError):
        dataset[75]
    with pytest.raises(ValueError, match="pcd9999"):
        dataset["pcd9999"]


def test_rects_are_the_label_file(dataset, cornell_root):
    rows = [tuple(map(float, line.split())) for line in (cornell_root / "01" / "pcd0100cpos.txt").read_text().split("\n")
            if line.strip()]
    expected = np.array(rows).reshape(-1, 4, 2)  # lines are "x y", rounded to pixels as the reference reads them
    assert np.array_equal(dataset.rects("pcd0100"), np.round(expected))


def test_rgb_channels(cornell_root):
    d = ginnet.Dataset(str(cornell_root), channels="rgb", min_valid_depth=0.0)
    assert d[3]["input"].shape == (3, 224, 224)
    with pytest.raises(ValueError):
        ginnet.Dataset(str(cornell_root), channels="rgbdx")


def test_missing_folder_is_named(tmp_path):
    with pytest.raises(ValueError, match="nowhere"):
        ginnet.Dataset(str(tmp_path / "nowhere"))


def strip_timing(j):
    j = dict(j)
    j.pop("timing")
    j["per_image"] = [{k: v for k, v in im.items() if k not in ("forward_ms", "total_ms")} for im in j["per_image"]]
    return j


@pytest.mark.parametrize("checkpoint,split,options", [(MODEL_RGBD, "seq:0.8", []), (MODEL_RGB, "fold:2/5", ["--top-k", "3"])])
def test_evaluate_equals_cli(tmp_path, dataset, cornell_root, checkpoint, split, options):
    out = tmp_path / "eval.json"
    run_grasp("eval", "--checkpoint", checkpoint, "--data", cornell_root, "--split", split, "--json", out, *options)
    cli = json.loads(out.read_text())
    top_k = int(options[1]) if options else 1
    got = ginnet.evaluate(ginnet.load(str(checkpoint)), dataset, split, top_k=top_k)
    assert got["images"] == cli["images"] >= 15 and got["correct"] == cli["correct"]
    assert [im["success"] for im in got["per_image"]] == [im["success"] for im in cli["per_image"]]
    a, b = strip_timing(got), strip_timing(cli)
    assert a.keys() == b.keys()
    for x, y in zip(a["per_image"], b["per_image"]):
        assert x["id"] == y["id"] and x["success"] == y["success"]
        assert x["max_iou"] == pytest.approx(y["max_iou"], abs=1e-9)
    assert {k: v for k, v in a.items() if k != "per_image"} == {k: v for k, v in b.items() if k != "per_image"}


def test_evaluate_checks_its_options(dataset):
    model = ginnet.load(str(MODEL_RGBD))
    with pytest.raises(ValueError, match="split"):
        ginnet.evaluate(model, dataset, "bogus:1")
    with pytest.raises(ValueError, match="iou: expected a threshold in"):
        ginnet.evaluate(model, dataset, iou=1.5)


def test_evaluate_reports_progress_and_stops_on_an_exception_or_ctrl_c(dataset):
    import os
    import signal
    import threading
    import time
    model = ginnet.load(str(MODEL_RGBD))
    seen = []
    r = ginnet.evaluate(model, dataset, "fold:1/15", progress=seen.append)
    assert [e["position"] for e in seen] == list(range(1, r["images"] + 1)) and seen[-1]["total"] == r["images"]
    assert [e["id"] for e in seen] == [im["id"] for im in r["per_image"]]
    assert seen[-1]["correct_so_far"] == r["correct"]

    class Stop(Exception):
        pass

    def stop_at_3(e):
        if e["position"] == 3:
            raise Stop("enough")

    with pytest.raises(Stop, match="enough"):
        ginnet.evaluate(model, dataset, "all", progress=stop_at_3)
    # Ctrl-C: SIGINT while the engine works stops at the next image with KeyboardInterrupt.
    timer = threading.Timer(0.5, os.kill, (os.getpid(), signal.SIGINT))
    t = time.perf_counter()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        ginnet.evaluate(model, dataset, "all", batch_size=1)
    stopped = time.perf_counter() - t
    timer.join()
    full = time.perf_counter()
    after = ginnet.evaluate(model, dataset, "fold:1/15")  # the model still works, in the same mode
    per_image = (time.perf_counter() - full) / after["images"]
    assert stopped < 0.5 + 20 * per_image < 75 * per_image, (stopped, per_image)
    assert after == r or strip_timing(after) == strip_timing(r)
