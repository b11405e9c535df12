// ONNX export (the only user of libonnx and protobuf, linked only here): a grasp model's eval-mode graph, traced from the engine's own forward (ag::OpTrace), as an ONNX model.
#pragma once
#include <filesystem>
#include <map>
#include <string>

#include "nn/models/grasp_model.h"

namespace grasp::interop {

using nn::GraspModel;

struct OnnxExportOptions {
  int opset = 13;              // ONNX operator set, 13..17
  bool dynamic_batch = false;  // input and outputs [N, ...] (checked by tracing at two batch sizes)
  int height = 224, width = 224;
  std::string doc;             // free text stored as the graph's doc string (e.g. the source checkpoint)
};

struct OnnxExportSummary {
  int nodes = 0;
  int initializers = 0;
  int64_t initializer_values = 0;      // floats and integers stored in the file
  std::map<std::string, int> op_types;  // ONNX op type -> nodes
  std::string bytes;                    // the serialised ModelProto
};

// Traces model.forward on an [N, C, H, W] input in eval mode without gradients (the model's
// train/eval state is restored afterwards), converts every op that the four outputs depend on
// (x -> pos, cos, sin, width), checks the model with the ONNX checker and returns it serialised.
// Throws naming the op when an op has no ONNX form (e.g. training-mode dropout) or, with
// dynamic_batch, when a value does not scale with the batch.
OnnxExportSummary export_onnx(GraspModel& model, const OnnxExportOptions& options);
// The same, written atomically to `path`.
OnnxExportSummary export_onnx(GraspModel& model, const std::filesystem::path& path, const OnnxExportOptions& options);

}  // namespace grasp::interop
