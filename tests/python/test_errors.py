# Bad input gives the engine's one-line messages as Python exceptions, never a crash: a wrong dtype or
# shape names the expected one, a missing file is FileNotFoundError, a VQ-VAE is no grasp model. And the stub
# (python/ginnet/_ginnet.pyi) names what the extension has.
import ast
import pathlib
import warnings

import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGBD, MODEL_VQVAE, SOURCE

RGB = np.zeros((96, 128, 3), np.uint8)
DEPTH = np.full((96, 128), 0.6, np.float32)


def test_missing_file_is_file_not_found(tmp_path):
    with pytest.raises(FileNotFoundError, match="load: expected an existing file, got '.*nope.safetensors'"):
        ginnet.load(str(tmp_path / "nope.safetensors"))
    with pytest.raises(FileNotFoundError, match="read_rgb: expected an existing file"):
        ginnet.read_rgb(str(tmp_path / "x.png"))
    with pytest.raises(FileNotFoundError, match="read_depth: expected an existing file"):
        ginnet.read_depth(str(tmp_path / "x.tiff"))


def test_paths_may_be_pathlib_paths(tmp_path):
    assert ginnet.load(MODEL_RGBD).arch == "ginnet"  # a pathlib.Path, as str
    with pytest.raises(FileNotFoundError):
        ginnet.read_rgb(tmp_path / "x.png")
    with pytest.raises(TypeError):
        ginnet.load(42)


def test_missing_file_suggests_a_close_name():
    with pytest.raises(FileNotFoundError, match="did you mean"):
        ginnet.load(str(MODEL_RGBD).replace("cornell75", "cornel75"))


def test_a_vqvae_is_no_grasp_model():
    with pytest.raises(ValueError) as e:
        ginnet.load(str(MODEL_VQVAE))
    assert "vqvae" in str(e.value).lower()


def test_a_file_that_is_no_checkpoint(tmp_path):
    bad = tmp_path / "bad.safetensors"
    bad.write_bytes(b"\x10\x00\x00\x00\x00\x00\x00\x00{not json at all}")
    with pytest.raises(ValueError):
        ginnet.load(str(bad))
    with pytest.raises(ValueError):
        ginnet.read_rgb(str(bad))


@pytest.fixture(scope="module")
def model():
    return ginnet.load(str(MODEL_RGBD))


@pytest.mark.parametrize("rgb", [RGB.astype(np.float32), RGB[:, :, 0], np.zeros((96, 128, 4), np.uint8),
                                 RGB.astype(">u2")])
def test_wrong_rgb_names_the_expected_array(model, rgb):
    with pytest.raises(ValueError, match=r"rgb: expected an H x W x 3 uint8 array .*, got a .* array of shape"):
        model.predict(rgb, DEPTH, crop="center", crop_size=64)


@pytest.mark.parametrize("depth", [DEPTH.astype(np.int32), DEPTH[:, :, None], DEPTH.astype(np.float16)])
def test_wrong_depth_names_the_expected_array(model, depth):
    with pytest.raises(ValueError, match=r"depth: expected an H x W float32 array \(metres\) or uint16 array"):
        model.predict(RGB, depth, crop="center", crop_size=64)


def test_not_arrays_are_type_errors(model):
    with pytest.raises(TypeError, match="numpy.ndarray"):  # pybind11 names the signature
        model.predict(RGB.tolist(), DEPTH)
    with pytest.raises(TypeError):
        model.forward([[0.0]])


def test_depth_not_an_array(model):
    with pytest.raises(ValueError, match="depth: expected a numpy array or None"):
        model.predict(RGB, "depth.tiff")


def test_sizes_that_differ(model):
    with pytest.raises(ValueError, match="expected the same size, got 128 x 96 and 100 x 96"):
        model.predict(RGB, np.full((96, 100), 0.6, np.float32))


def test_rgbd_model_without_depth(model):
    with pytest.raises(ValueError, match="takes 4 input channels .* so it needs a depth image"):
        model.predict(RGB)


def test_options_are_checked_with_python_names(model):
    with pytest.raises(ValueError, match="top_k: expected at least 1, got 0"):
        model.predict(RGB, DEPTH, top_k=0)
    with pytest.raises(ValueError, match="min_distance: expected at least 1"):
        model.predict(RGB, DEPTH, min_distance=0)
    with pytest.raises(ValueError, match="scale: expected a positive factor"):
        model.predict(RGB, DEPTH, scale=-1.0)
    with pytest.raises(ValueError, match="crop"):
        model.predict(RGB, DEPTH, crop="tile")
    with pytest.raises(ValueError, match="rgb: .*224"):  # one 224 px tile does not fit a 128 x 96 frame
        model.predict(RGB, DEPTH)
    with pytest.raises(TypeError):  # options after top_k are keywords only
        model.predict(RGB, DEPTH, 1, True)


def test_missing_depth_is_filled_with_a_warning_and_too_little_is_refused(model):
    d = DEPTH.copy()
    d[:10] = np.nan
    with pytest.warns(UserWarning):
        model.predict(RGB, d, crop="center", crop_size=64)
    assert np.isnan(d[:10]).all() and (d[10:] == np.float32(0.6)).all()  # the caller's array is not written
    with pytest.raises(ValueError, match="depth"):
        model.predict(RGB, np.full((96, 128), np.nan, np.float32), crop="center", crop_size=64)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # -W error: the warning raises, no crash
        with pytest.raises(UserWarning):
            model.predict(RGB, d, crop="center", crop_size=64)


def test_non_contiguous_rgb_is_accepted(model):
    rng = np.random.default_rng(5)
    big = rng.integers(0, 255, size=(96, 256, 3), dtype=np.uint8)
    view = big[:, ::2]  # strided
    assert not view.flags.c_contiguous
    a = model.predict(view, DEPTH, 3, crop="center", crop_size=64, threshold=0.0)
    b = model.predict(np.ascontiguousarray(view), DEPTH, 3, crop="center", crop_size=64, threshold=0.0)
    assert [repr(g) for g in a] == [repr(g) for g in b]
    fortran = np.asfortranarray(DEPTH)
    c = model.predict(np.ascontiguousarray(view), fortran, 3, crop="center", crop_size=64, threshold=0.0)
    assert [repr(g) for g in c] == [repr(g) for g in b]


def test_forward_wrong_input_names_the_expected_shape(model):
    with pytest.raises(ValueError, match=r"x: expected a float32 array N x 4 x H x W .*, got a float64 array of shape \(1, 4, 32, 32\)"):
        model.forward(np.zeros((1, 4, 32, 32)))
    with pytest.raises(ValueError, match=r"N x 4 x H x W .* got a float32 array of shape \(1, 3, 32, 32\)"):
        model.forward(np.zeros((1, 3, 32, 32), np.float32))
    with pytest.raises(ValueError, match="N x 4 x H x W"):
        model.forward(np.zeros((32, 32), np.float32))


def test_stub_names_what_the_extension_has():
    stub = ast.parse((SOURCE / "python" / "ginnet" / "_ginnet.pyi").read_text())
    top = {n.name for n in stub.body if isinstance(n, (ast.FunctionDef, ast.ClassDef))}
    top |= {n.target.id for n in stub.body if isinstance(n, ast.AnnAssign)}
    module = {n for n in dir(ginnet._ginnet) if not n.startswith("_")} | {"__version__"}
    assert top == module
    for cls in (n for n in stub.body if isinstance(n, ast.ClassDef)):
        members = {m.name for m in cls.body if isinstance(m, ast.FunctionDef) and not m.name.startswith("__")}
        members |= {m.target.id for m in cls.body if isinstance(m, ast.AnnAssign)}
        real = {m for m in dir(getattr(ginnet, cls.name)) if not m.startswith("_")}
        assert members == real, cls.name
