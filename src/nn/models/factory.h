// Building a grasp model from its configuration (architecture name and options).
#pragma once
#include <memory>
#include <vector>

#include "nn/models/grasp_model.h"

namespace grasp::nn {

// Known architecture names, for messages and CLI help.
std::vector<std::string> grasp_architectures();

// Builds the architecture named by config.arch; throws naming the known ones otherwise.
std::shared_ptr<GraspModel> make_model(const ModelConfig& config);

}  // namespace grasp::nn
