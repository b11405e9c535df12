#!/usr/bin/python3
"""The ONNX checker of Debian's python3-onnx, with shape inference (full_check), on each file given."""
import sys

import onnx

for path in sys.argv[1:]:
    model = onnx.load(path)
    onnx.checker.check_model(model, full_check=True)
    inferred = onnx.shape_inference.infer_shapes(model, check_type=True, strict_mode=True)
    outs = {o.name: [d.dim_param or d.dim_value for d in o.type.tensor_type.shape.dim] for o in inferred.graph.output}
    print(f"{path}: opset {model.opset_import[0].version}, {len(model.graph.node)} nodes, outputs {outs}: ok")
