# Shared helpers of the ginnet pytest suites: the committed models, the shared data (skipped without it,
# failed under GRASP_REQUIRE_SHARED=1, as the C++ tests do), and the `grasp` binary the parity tests compare with.
import json
import os
import pathlib
import subprocess

import pytest

import ginnet

SOURCE = pathlib.Path(os.environ.get("GRASP_SOURCE_DIR", pathlib.Path(__file__).resolve().parents[2]))
GRASP = os.environ.get("GRASP_BINARY", str(SOURCE / "build" / "grasp"))
MODEL_RGBD = SOURCE / "models" / "ginnet_cornell75.safetensors"  # GI-NNet, RGB-D
MODEL_RGB = SOURCE / "models" / "rginnet_cornell75_f0.1.safetensors"  # RGI-NNet, RGB only
MODEL_VQVAE = SOURCE / "models" / "vqvae_cornell75.safetensors"  # no grasp model


def shared(relative):
    """A file of the shared data folder; skips the test without it (fails under GRASP_REQUIRE_SHARED=1)."""
    path = pathlib.Path(ginnet.shared_dir()) / relative
    if not path.is_file():
        message = f"shared file {path} not found (GRASP_SHARED_DIR)"
        if os.environ.get("GRASP_REQUIRE_SHARED") == "1":
            pytest.fail(message + " and GRASP_REQUIRE_SHARED=1")
        pytest.skip(message)
    return path


def cornell(n):
    """(rgb, depth) paths of Cornell sample pcdNNNN."""
    return shared(f"data/cornell/01/pcd{n:04d}r.png"), shared(f"data/cornell/01/pcd{n:04d}d.tiff")


def run_grasp(*args):
    """Runs the grasp binary; its stdout. Fails the test with its stderr when it fails."""
    r = subprocess.run([GRASP, *map(str, args)], capture_output=True, text=True)
    assert r.returncode == 0, f"grasp {' '.join(map(str, args))}: exit {r.returncode}\n{r.stderr}"
    return r.stdout


def cli_predict(tmp_path, checkpoint, rgb, depth=None, *options):
    """The grasps of `grasp predict --json` (a list of dicts)."""
    out = tmp_path / "predict.json"
    args = ["predict", "--checkpoint", checkpoint, "--rgb", rgb, "--json", out, *options]
    if depth is not None:
        args += ["--depth", depth]
    run_grasp(*args)
    return json.loads(out.read_text())["grasps"]


@pytest.fixture(scope="session")
def model_rgbd():
    return ginnet.load(str(MODEL_RGBD))


@pytest.fixture(scope="session")
def model_rgb():
    return ginnet.load(str(MODEL_RGB))
