// `grasp export --checkpoint W --weights OUT`: the model of a training checkpoint without its optimizer state.
#include <cstdio>
#include <memory>
#include <string>

#include "cli/command.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"

namespace {

using namespace grasp;

struct ExportArgs {
  std::string checkpoint, weights;
};

// Keeps the model tensors and the metadata (architecture, resolved config, step, epoch, metrics);
// drops the optimizer state ("optim.*") and the generator state, which only resuming needs.
int run_export(const ExportArgs& a) {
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

const bool registered = grasp::cli::register_command(
    {"export", "Write a checkpoint's model weights without the optimizer state (--weights OUT.safetensors)",
     [](CLI::App& sub) {
       auto a = std::make_shared<ExportArgs>();
       sub.add_option("--checkpoint", a->checkpoint, "Checkpoint written by grasp train")->required()->check(CLI::ExistingFile);
       sub.add_option("--weights", a->weights, "Output: the model tensors and metadata, no optimizer state")->required();
       return [a] { return run_export(*a); };
     }});

}  // namespace
