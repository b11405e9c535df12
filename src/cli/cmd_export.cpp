// `grasp export --checkpoint W --weights OUT | --onnx OUT.onnx`: model weights without optimizer state, or an ONNX graph.
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "cli/command.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "interop/onnx_export.h"

namespace {

using namespace grasp;

struct ExportArgs {
  std::string checkpoint, weights, onnx;
  interop::OnnxExportOptions onnx_options;
};

// Keeps the model tensors and the metadata (architecture, resolved config, step, epoch, metrics);
// drops the optimizer state ("optim.*") and the generator state, which only resuming needs.
int run_weights(const ExportArgs& a) {
  GRASP_CHECK(a.weights != a.checkpoint, "--weights: expected a file other than --checkpoint, got the same '", a.weights, "'");
  const SafeTensorsFile in = read_safetensors(a.checkpoint);
  GRASP_CHECK(nn::read_checkpoint_meta(in).has_value(), a.checkpoint,
              ": expected a checkpoint written by grasp train (metadata 'model'), got none");
  SafeTensorsFile out;
  out.metadata = in.metadata;
  out.metadata.erase("generator");
  out.metadata["weights_only"] = "true";
  size_t dropped = 0;
  for (const auto& [name, t] : in.tensors) {
    if (name.rfind("optim.", 0) == 0) {
      ++dropped;
      continue;
    }
    out.tensors.emplace(name, t);
  }
  write_safetensors(a.weights, out);
  std::printf("export: %s -> %s: %zu model tensors, %zu optimizer tensors dropped\n", a.checkpoint.c_str(),
              a.weights.c_str(), out.tensors.size(), dropped);
  return 0;
}

// The eval graph of any model `load_model` reads (our checkpoints, converted PyTorch weights).
int run_onnx(const ExportArgs& a) {
  GRASP_CHECK(a.onnx != a.checkpoint, "--onnx: expected a file other than --checkpoint, got the same '", a.onnx, "'");
  auto model = nn::load_model(a.checkpoint);
  interop::OnnxExportOptions o = a.onnx_options;
  o.doc = "exported by grasp export from " + std::filesystem::path(a.checkpoint).filename().string();
  const interop::OnnxExportSummary s = interop::export_onnx(*model, a.onnx, o);
  std::string ops;
  for (const auto& [type, count] : s.op_types) ops += (ops.empty() ? "" : ", ") + type + " " + std::to_string(count);
  std::printf("export: %s (%s, %d input channels) -> %s: opset %d, input x [%s, %d, %d, %d], outputs pos cos sin width;\n"
              "  %d nodes (%s), %d initializers (%lld values), %.1f MB, checked by the ONNX checker\n",
              a.checkpoint.c_str(), model->config.arch.c_str(), model->config.input_channels, a.onnx.c_str(), o.opset,
              o.dynamic_batch ? "N" : "1", model->config.input_channels, o.height, o.width, s.nodes, ops.c_str(),
              s.initializers, static_cast<long long>(s.initializer_values), s.bytes.size() / 1e6);
  return 0;
}

int run_export(const ExportArgs& a) {
  GRASP_CHECK(a.weights.empty() != a.onnx.empty(), "export: expected exactly one of --weights and --onnx");
  return a.onnx.empty() ? run_weights(a) : run_onnx(a);
}

const bool registered = grasp::cli::register_command(
    {"export", "Write a checkpoint's model weights without the optimizer state (--weights) or as an ONNX graph (--onnx)",
     [](CLI::App& sub) {
       auto a = std::make_shared<ExportArgs>();
       sub.add_option("--checkpoint", a->checkpoint, "Checkpoint (grasp train's, or converted PyTorch weights for --onnx)")
           ->required()
           ->check(CLI::ExistingFile);
       sub.add_option("--weights", a->weights, "Output: the model tensors and metadata, no optimizer state");
       sub.add_option("--onnx", a->onnx, "Output: the eval-mode graph as ONNX (input x [N, C, H, W]; outputs pos, cos, sin, width)");
       sub.add_option("--opset", a->onnx_options.opset, "ONNX operator set (13..17)")->capture_default_str()->check(CLI::Range(13, 17));
       sub.add_flag("--dynamic-batch", a->onnx_options.dynamic_batch, "ONNX input and outputs with a variable batch N (default 1)");
       sub.add_option("--size", a->onnx_options.height, "ONNX input side (height = width)")->capture_default_str()->check(CLI::PositiveNumber);
       return [a] {
         a->onnx_options.width = a->onnx_options.height;
         return run_export(*a);
       };
     }});

}  // namespace
