#!/usr/bin/env python3
"""GI-NNet at batch 1 from Python (the ginnet module), for scripts/bench_compare.sh: Model.forward on a
[1, 4, 224, 224] input (what `grasp bench`'s ginnet_infer case times) and Model.predict on a 224 x 224
RGB-D frame with crop="center" (one such forward plus framing and detection). Median of --repeats timed
calls after one untimed call each, as grasp bench does. Prints one JSON object.

    PYTHONPATH=build/python OMP_NUM_THREADS=2 /usr/bin/python3 scripts/bench_python.py --repeats 20
"""
import argparse
import json
import pathlib
import statistics
import time

import numpy as np

import ginnet


def median_ms(f, repeats):
    f()  # warm-up
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return statistics.median(times) * 1e3


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--checkpoint", default=str(pathlib.Path(__file__).resolve().parent.parent / "models" /
                                                "ginnet_cornell75.safetensors"))
    p.add_argument("--repeats", type=int, default=20)
    a = p.parse_args()
    model = ginnet.load(a.checkpoint)
    rng = np.random.default_rng(2)
    x = rng.standard_normal((1, 4, 224, 224)).astype(np.float32)
    rgb = rng.integers(0, 255, size=(224, 224, 3), dtype=np.uint8)
    depth = (0.6 + 0.05 * rng.random((224, 224))).astype(np.float32)
    out = {"python_forward_ms": median_ms(lambda: model.forward(x), a.repeats),
           "python_predict_ms": median_ms(lambda: model.predict(rgb, depth, crop="center"), a.repeats),
           "python_repeats": a.repeats, "ginnet_version": ginnet.__version__}
    print(json.dumps(out))


if __name__ == "__main__":
    main()
