# Model.forward against `grasp forward` bit for bit (safetensors in, safetensors out), and its zero-copy
# results: views of the engine's output buffers that keep them alive.
import gc
import json
import struct

import numpy as np
import pytest

import ginnet
from conftest import MODEL_RGB, MODEL_RGBD, run_grasp


def write_safetensors(path, tensors):
    header, blobs, offset = {}, [], 0
    for name, a in tensors.items():
        a = np.ascontiguousarray(a, dtype="<f4")
        header[name] = {"dtype": "F32", "shape": list(a.shape), "data_offsets": [offset, offset + a.nbytes]}
        blobs.append(a.tobytes())
        offset += a.nbytes
    text = json.dumps(header).encode()
    text += b" " * (-len(text) % 8)
    path.write_bytes(struct.pack("<Q", len(text)) + text + b"".join(blobs))


def read_safetensors(path):
    data = path.read_bytes()
    (n,) = struct.unpack("<Q", data[:8])
    header = json.loads(data[8:8 + n])
    out = {}
    for name, h in header.items():
        if name == "__metadata__":
            continue
        assert h["dtype"] == "F32", h
        b, e = h["data_offsets"]
        out[name] = np.frombuffer(data[8 + n + b:8 + n + e], dtype="<f4").reshape(h["shape"])
    return out


def bits(a):
    return np.ascontiguousarray(a, dtype=np.float32).view(np.uint32)


@pytest.mark.parametrize("checkpoint,shape", [(MODEL_RGBD, (2, 4, 64, 96)), (MODEL_RGBD, (4, 32, 32)),
                                              (MODEL_RGB, (1, 3, 64, 64))])
def test_forward_equals_cli_bit_for_bit(tmp_path, checkpoint, shape):
    x = np.random.default_rng(1).standard_normal(shape).astype(np.float32)
    write_safetensors(tmp_path / "x.safetensors", {"input": x})
    run_grasp("forward", "--checkpoint", checkpoint, "--input", tmp_path / "x.safetensors", "--out",
              tmp_path / "y.safetensors")
    cli = read_safetensors(tmp_path / "y.safetensors")
    y = ginnet.load(str(checkpoint)).forward(x)
    assert sorted(y) == ["cos", "pos", "sin", "width"] == sorted(cli)
    for name in y:
        assert y[name].dtype == np.float32 and y[name].shape == cli[name].shape
        assert np.array_equal(bits(y[name]), bits(cli[name])), name


def test_forward_results_are_views_that_keep_the_engine_buffer_alive():
    model = ginnet.load(str(MODEL_RGBD))
    x = np.random.default_rng(2).standard_normal((1, 4, 32, 32)).astype(np.float32)
    y = model.forward(x)
    pos = y["pos"]
    assert not pos.flags.owndata and pos.base is not None  # not a copy: the engine's tensor is the base
    assert pos.flags.c_contiguous and pos.shape == (1, 32, 32)
    assert not np.may_share_memory(pos, x)
    assert not any(np.may_share_memory(pos, y[k]) for k in ("cos", "sin", "width"))
    kept = pos.copy()
    del y, model
    gc.collect()
    z = ginnet.load(str(MODEL_RGBD)).forward(np.zeros((1, 4, 32, 32), np.float32))  # reuses freed buffers
    assert np.array_equal(bits(pos), bits(kept))  # still the first result
    assert not np.array_equal(bits(z["pos"]), bits(kept))


def test_forward_twice_gives_the_same_bits():
    model = ginnet.load(str(MODEL_RGBD))
    x = np.random.default_rng(3).standard_normal((2, 4, 64, 64)).astype(np.float32)
    a, b = model.forward(x), model.forward(x)
    for k in a:
        assert np.array_equal(bits(a[k]), bits(b[k]))


def test_forward_accepts_non_contiguous_input():
    model = ginnet.load(str(MODEL_RGBD))
    base = np.random.default_rng(4).standard_normal((1, 64, 64, 4)).astype(np.float32)
    x = base.transpose(0, 3, 1, 2)  # N x C x H x W, channels-last in memory
    assert not x.flags.c_contiguous
    a, b = model.forward(x), model.forward(np.ascontiguousarray(x))
    for k in a:
        assert np.array_equal(bits(a[k]), bits(b[k]))


def has_bf16():
    with open("/proc/cpuinfo") as f:
        return "avx512_bf16" in f.read()


def test_precision_is_per_model(tmp_path):
    # model.precision = "bf16" is grasp forward --precision bf16, bit for bit, while another model in
    # another thread keeps fp32 (the engine's precision is set per thread, not for the process).
    import threading
    fp32_model, bf16_model = ginnet.load(str(MODEL_RGBD)), ginnet.load(str(MODEL_RGBD))
    assert fp32_model.precision == "fp32"
    with pytest.raises(ValueError, match="precision: expected fp32 or bf16, got 'fp16'"):
        bf16_model.precision = "fp16"
    if not has_bf16():
        with pytest.raises(ValueError, match="AVX512_BF16"):
            bf16_model.precision = "bf16"
        pytest.skip("this CPU has no AVX512_BF16")
    bf16_model.precision = "bf16"
    assert bf16_model.precision == "bf16" and "bf16" in repr(bf16_model)
    x = np.random.default_rng(7).standard_normal((1, 4, 64, 64)).astype(np.float32)
    write_safetensors(tmp_path / "x.safetensors", {"input": x})
    cli = {}
    for p in ("fp32", "bf16"):
        run_grasp("forward", "--checkpoint", MODEL_RGBD, "--input", tmp_path / "x.safetensors", "--out",
                  tmp_path / f"{p}.safetensors", "--precision", p)
        cli[p] = read_safetensors(tmp_path / f"{p}.safetensors")
    assert not np.array_equal(bits(cli["fp32"]["pos"]), bits(cli["bf16"]["pos"]))  # bf16 changes the bits
    results = {"fp32": [], "bf16": []}

    def work(name, model):
        for _ in range(5):
            results[name].append(model.forward(x))

    threads = [threading.Thread(target=work, args=("fp32", fp32_model)),
               threading.Thread(target=work, args=("bf16", bf16_model))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for p in ("fp32", "bf16"):
        assert len(results[p]) == 5
        for y in results[p]:
            for k in y:
                assert np.array_equal(bits(y[k]), bits(cli[p][k])), (p, k)
