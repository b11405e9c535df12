#!/usr/bin/env python3
"""Writes the seeds of tests/fuzz/corpus/torch_pickle: small torch.save files and bare pickles, made
with the standard library only (a stand-in `torch` module, so no PyTorch is needed).

Run from anywhere: python3 tests/fuzz/gen_torch_pickle_seeds.py  (rewrites the seed-* files).
With --real DIR it also writes the object pickles of the two released files in
../shared/weights/original into DIR (e.g. build-fuzz/corpus/torch_pickle, the fuzzer's work corpus):
nothing from ../shared goes into the repository."""
import collections
import io
import os
import pickle
import pickletools
import struct
import sys
import types
import zipfile

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "corpus", "torch_pickle")
SHARED = os.environ.get("GRASP_SHARED_DIR", os.path.join(HERE, "..", "..", "..", "shared"))


def stand_in(module, name, obj):
    """Registers obj as module.name so that pickle names it by GLOBAL (nothing of it is ever run)."""
    parts = module.split(".")
    for i in range(1, len(parts) + 1):  # the parent packages too, so that the name imports
        sys.modules.setdefault(".".join(parts[:i]), types.ModuleType(".".join(parts[:i])))
    mod = sys.modules[module]
    setattr(mod, name, obj)
    obj.__module__, obj.__qualname__ = module, name
    return obj


def _fn(*args):
    raise RuntimeError("a stand-in; never called")


FloatStorage = stand_in("torch", "FloatStorage", type("FloatStorage", (), {}))
LongStorage = stand_in("torch", "LongStorage", type("LongStorage", (), {}))
rebuild_tensor_v2 = stand_in("torch._utils", "_rebuild_tensor_v2", types.FunctionType(_fn.__code__, {}))
rebuild_parameter = stand_in("torch._utils", "_rebuild_parameter", types.FunctionType(_fn.__code__, {}))


class Module:
    """A stand-in nn.Module: pickled as NEWOBJ + BUILD of its __dict__, as torch.save does."""

    def __init__(self, params=(), buffers=(), modules=(), non_persistent=()):
        self.training = False
        self._parameters = collections.OrderedDict(params)
        self._buffers = collections.OrderedDict(buffers)
        self._non_persistent_buffers_set = set(non_persistent)
        self._modules = collections.OrderedDict(modules)


Net = stand_in("inference.models.tiny", "Net", type("Net", (Module,), {}))
Conv2d = stand_in("torch.nn.modules.conv", "Conv2d", type("Conv2d", (Module,), {}))
BatchNorm2d = stand_in("torch.nn.modules.batchnorm", "BatchNorm2d", type("BatchNorm2d", (Module,), {}))


class Storage:
    def __init__(self, kind, key, data, location="cpu"):
        self.kind, self.key, self.data, self.location = kind, key, data, location
        self.numel = len(data) // (8 if kind is LongStorage else 4)


class Tensor:
    def __init__(self, storage, offset, size, stride, parameter=False):
        self.storage, self.offset, self.size, self.stride, self.parameter = storage, offset, size, stride, parameter

    def __reduce_ex__(self, protocol):
        plain = (rebuild_tensor_v2, (self.storage, self.offset, tuple(self.size), tuple(self.stride), False,
                                     collections.OrderedDict()))
        if not self.parameter:
            return plain
        return (rebuild_parameter, (Tensor(self.storage, self.offset, self.size, self.stride), True,
                                    collections.OrderedDict()))


class Pickler(pickle.Pickler):
    def __init__(self, f, protocol, legacy):
        super().__init__(f, protocol=protocol)
        self.legacy, self.storages = legacy, collections.OrderedDict()

    def persistent_id(self, obj):
        if isinstance(obj, Storage):
            self.storages[obj.key] = obj
            pid = ("storage", obj.kind, obj.key, obj.location, obj.numel)
            return pid + (None,) if self.legacy else pid
        return None


def dumps(obj, protocol=2, legacy=False):
    f = io.BytesIO()
    p = Pickler(f, protocol, legacy)
    p.dump(obj)
    return f.getvalue(), p.storages


def zip_file(obj, folder="archive", compression=zipfile.ZIP_STORED):
    pkl, storages = dumps(obj)
    f = io.BytesIO()
    with zipfile.ZipFile(f, "w", compression) as z:
        z.writestr(folder + "/data.pkl", pkl)
        for key, s in storages.items():
            z.writestr(folder + "/data/" + key, s.data)
        z.writestr(folder + "/version", "3\n")
    return f.getvalue()


def legacy_file(obj, count_delta=0):
    out = io.BytesIO()
    for header in (0x1950A86A20F9469CFC6C, 1001,
                   {"protocol_version": 1001, "little_endian": True, "type_sizes": {"short": 2, "int": 4, "long": 4}}):
        pickle.dump(header, out, protocol=2)
    pkl, storages = dumps(obj, legacy=True)
    out.write(pkl)
    pickle.dump(list(storages.keys()), out, protocol=2)
    for s in storages.values():
        out.write(struct.pack("<q", s.numel + count_delta) + s.data)
    return out.getvalue()


def f32(*v):
    return struct.pack("<%df" % len(v), *v)


def state_dict():
    w = Storage(FloatStorage, "0", f32(1, 2, 3, 4, 5, 6))
    n = Storage(LongStorage, "1", struct.pack("<q", 7))
    return collections.OrderedDict([
        ("conv1.weight", Tensor(w, 0, [2, 3], [3, 1])),
        ("conv1.weight_t", Tensor(w, 0, [3, 2], [1, 3])),  # a transposed view of the same storage
        ("conv1.bias", Tensor(w, 4, [2], [1])),             # an offset into it
        ("bn1.num_batches_tracked", Tensor(n, 0, [], [])),
    ])


def module(location="cpu"):
    w = Storage(FloatStorage, "10", f32(*range(8)), location)
    m = Storage(FloatStorage, "11", f32(0.5, 0.25), location)
    n = Storage(LongStorage, "12", struct.pack("<q", 3), location)
    conv = Conv2d(params=[("weight", Tensor(w, 0, [2, 1, 2, 2], [4, 4, 2, 1], True)), ("bias", None)])
    bn = BatchNorm2d(params=[("weight", Tensor(m, 0, [2], [1], True))],
                     buffers=[("running_mean", Tensor(m, 0, [2], [1])), ("num_batches_tracked", Tensor(n, 0, [], [])),
                              ("scratch", Tensor(m, 0, [2], [1]))], non_persistent=["scratch"])
    return Net(modules=[("conv1", conv), ("bn1", bn), ("gone", None)])


class Evil:
    def __reduce__(self):
        return (os.system, ("touch /tmp/grasp_fuzz_seed_PWNED",))


def real_pickles():
    """The object pickles of the released files: archive/data.pkl, and the legacy stream's fourth pickle."""
    out = {}
    zpath = os.path.join(SHARED, "weights", "original", "ginnet_epoch_06_iou_0.99")
    if os.path.exists(zpath):
        with zipfile.ZipFile(zpath) as z:
            out["real-ginnet-data.pkl"] = z.read("archive/data.pkl")
    lpath = os.path.join(SHARED, "weights", "original", "grconvnet3_ch16_epoch_30_iou_0.97")
    if os.path.exists(lpath):
        with open(lpath, "rb") as f:
            data = f.read()
        pos = 0
        for i in range(4):  # magic, protocol version, system info, then the object pickle
            end = next(pos + at + 1 for op, _, at in pickletools.genops(io.BytesIO(data[pos:])) if op.name == "STOP")
            if i == 3:
                out["real-grconvnet3-object.pkl"] = data[pos:end]
            pos = end
    return out


SEEDS = {
    "seed-zip-state-dict.pt": zip_file(state_dict()),
    "seed-zip-module-cuda.pt": zip_file(module("cuda:0"), folder="tiny_epoch_01"),
    "seed-zip-wrapped.pt": zip_file({"epoch": 3, "state_dict": state_dict()}),
    "seed-legacy-state-dict.pt": legacy_file(state_dict()),
    "seed-legacy-module.pt": legacy_file(module("cuda:0")),
    "seed-pkl-state-dict.pkl": dumps(state_dict())[0],
    "seed-pkl-module.pkl": dumps(module())[0],
    "seed-pkl-proto4-state-dict.pkl": dumps(state_dict(), protocol=4)[0],
    "seed-pkl-proto5-values.pkl": pickle.dumps({"b": b"\x00\x01", "ba": bytearray(b"xy"), "s": {1, 2},
                                                "fs": frozenset([3]), "big": 1 << 80, "neg": -(1 << 40), "f": 1.5,
                                                "t": (None, True, False), "l": [[], {}]}, protocol=5),
    "seed-pkl-evil.pkl": pickle.dumps(Evil(), protocol=2),
    "seed-broken-zip-deflated.pt": zip_file(state_dict(), compression=zipfile.ZIP_DEFLATED),
    "seed-broken-legacy-count.pt": legacy_file(state_dict(), count_delta=1),
}
SEEDS["seed-broken-zip-truncated.pt"] = SEEDS["seed-zip-state-dict.pt"][:-30]
SEEDS["seed-broken-legacy-truncated.pt"] = SEEDS["seed-legacy-state-dict.pt"][:-5]

if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    for name, data in SEEDS.items():
        assert len(data) < 64 * 1024, name
        with open(os.path.join(OUT, name), "wb") as f:
            f.write(data)
    if len(sys.argv) == 3 and sys.argv[1] == "--real":
        os.makedirs(sys.argv[2], exist_ok=True)
        for name, data in real_pickles().items():
            with open(os.path.join(sys.argv[2], name), "wb") as f:
                f.write(data)
    print("wrote %d seeds to %s" % (len(SEEDS), OUT))
