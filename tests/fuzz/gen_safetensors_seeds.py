#!/usr/bin/env python3
"""Writes the small synthetic safetensors seeds of tests/fuzz/corpus/safetensors (no numpy needed).

Run from anywhere: python3 tests/fuzz/gen_safetensors_seeds.py  (rewrites the seed-*.safetensors files)."""
import json
import os
import struct

OUT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "corpus", "safetensors")


def safetensors(tensors, metadata=None, pad=True):
    """tensors: list of (name, dtype, shape, raw bytes) -> file bytes laid out as the writer does."""
    header, data = {}, b""
    for name, dtype, shape, raw in tensors:
        header[name] = {"dtype": dtype, "shape": shape, "data_offsets": [len(data), len(data) + len(raw)]}
        data += raw
    if metadata:
        header["__metadata__"] = metadata
    text = json.dumps(header, separators=(",", ":")).encode()
    while pad and (len(text) + 8) % 8:
        text += b" "
    return struct.pack("<Q", len(text)) + text + data


def raw_header(text, data=b""):
    text = text.encode() if isinstance(text, str) else text
    return struct.pack("<Q", len(text)) + text + data


f32 = lambda *v: struct.pack("<%df" % len(v), *v)
SEEDS = {
    "f32-2x3": safetensors([("conv1.weight", "F32", [2, 3], f32(1, 2, 3, 4, 5, -6.5))]),
    "mixed-dtypes": safetensors([
        ("a.f64", "F64", [], struct.pack("<d", 3.25)),
        ("b.i64", "I64", [2], struct.pack("<2q", -1, 1 << 40)),
        ("c.i32", "I32", [1, 1], struct.pack("<i", 7)),
        ("d.u8", "U8", [3], b"\x00\x7f\xff"),
        ("e.bool", "BOOL", [2], b"\x00\x01"),
        ("f.f16", "F16", [2], b"\x00\x3c\x00\xc0"),
        ("g.empty", "F32", [0, 4], b""),
    ]),
    "metadata": safetensors([("bn.running_mean", "F32", [2], f32(0.5, 0.25))],
                            {"format": "pt", "arch": "ginnet", "epoch": "6"}),
    "no-tensors": safetensors([], {"note": "only metadata"}),
    "empty-object": raw_header("{}"),
    # Broken files: each should be rejected with a grasp::Error.
    "broken-truncated-data": safetensors([("w", "F32", [4], f32(1, 2, 3, 4))])[:-3],
    "broken-header-too-long": struct.pack("<Q", 1 << 40) + b"{}",
    "broken-short": b"\x02\x00\x00",
    "broken-json": raw_header('{"w": {"dtype": "F32", "shape": [1], "data_offsets": [0, 4]'),
    "broken-not-object": raw_header("[1, 2, 3]"),
    "broken-offsets-range": raw_header('{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,400]}}', f32(1)),
    "broken-offsets-size": raw_header('{"w":{"dtype":"F32","shape":[2],"data_offsets":[0,4]}}', f32(1, 2)),
    "broken-offsets-three": raw_header('{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4,8]}}', f32(1, 2)),
    "broken-negative-dim": raw_header('{"w":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}}', f32(1)),
    "broken-dtype": raw_header('{"w":{"dtype":"Q7","shape":[1],"data_offsets":[0,4]}}', f32(1)),
    "broken-dtype-type": raw_header('{"w":{"dtype":4,"shape":"x","data_offsets":[0,4]}}', f32(1)),
    "broken-missing-keys": raw_header('{"w":{"dtype":"F32"}}'),
    "broken-metadata": raw_header('{"__metadata__":{"k":1}}'),
    "crash-numel-overflow": raw_header('{"w":{"dtype":"F32","shape":[4294967296,4294967296],"data_offsets":[0,0]}}'),
}

if __name__ == "__main__":
    os.makedirs(OUT, exist_ok=True)
    for name, data in SEEDS.items():
        with open(os.path.join(OUT, ("%s.safetensors" if name.startswith("crash-") else "seed-%s.safetensors") % name), "wb") as f:
            f.write(data)
    print("wrote %d seeds to %s" % (len(SEEDS), OUT))
