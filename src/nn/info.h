// Model summaries (`grasp info`): per-layer output shapes and parameter counts from one traced forward.
#pragma once
#include <string>
#include <vector>

#include "nn/module.h"

namespace grasp::nn {

// Parameters with requires_grad (frozen ones, e.g. RGI-NNet's VQ-VAE encoder, are left out; buffers
// such as BN statistics and the VQ codebook are never parameters). Build optimizers from this list.
NamedTensors trainable_parameters(const Module& module);
int64_t num_trainable_parameters(const Module& module);

struct InfoOptions {
  std::string arch;         // ginnet | grconvnet | ggcnn | rginnet (grasp models) | vqvae
  std::string checkpoint;   // describe the model of this file instead (arch, channels from the file)
  int channel_size = 32;
  int input_channels = 0;   // 0: the architecture's default (ggcnn 1, vqvae/rginnet 3, others 4)
  int input_size = 224;     // the zero input is [1, C, S, S]
  int max_depth = 0;        // 0: top-level layers only; larger: nested layers too
};

struct LayerInfo {
  std::string name;    // registration path in the state dict, e.g. "ginnet.conv1" or "_encoder"
  std::string type;    // module type, e.g. "Conv2d"
  std::string layer;   // Layer::describe()
  Shape output_shape;
  int64_t params = 0;            // all parameters of the layer, frozen included
  int64_t trainable_params = 0;  // those with requires_grad
  int depth = 0;
};

struct ModelInfo {
  std::string arch;
  Shape input_shape;
  std::vector<std::pair<std::string, Shape>> outputs;  // "pos", ... or "reconstruction"
  std::vector<LayerInfo> layers;                        // call order, parents before their children
  int64_t total_params = 0;   // trainable parameters
  int64_t frozen_params = 0;  // parameters with requires_grad = false
};

int default_input_channels(const std::string& arch);
std::vector<std::string> info_architectures();

// Builds the model (or loads options.checkpoint: a grasp model or a VQ-VAE, frozen parts included),
// runs one eval-mode forward under NoGradGuard on zeros with a LayerTrace alive.
ModelInfo model_info(const InfoOptions& options);

std::string format_table(const ModelInfo& info);
// {"arch", "total_params", "frozen_params", "input_shape", "outputs", "layers": [{"name", "type",
// "layer", "output_shape", "params", "trainable_params",
// "depth"}]}
std::string format_json(const ModelInfo& info);

}  // namespace grasp::nn
