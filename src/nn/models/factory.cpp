// Architecture registry for grasp models.
#include "nn/models/factory.h"

#include <functional>
#include <map>

#include "common/check.h"
#include "nn/models/ggcnn.h"
#include "nn/models/ginnet.h"
#include "nn/models/grconvnet.h"
#include "nn/models/rginnet.h"

namespace grasp::nn {

namespace {
using Builder = std::function<std::shared_ptr<GraspModel>(const ModelConfig&)>;
const std::map<std::string, Builder>& builders() {
  static const std::map<std::string, Builder> table = {
      {"ginnet", [](const ModelConfig& c) { return std::make_shared<GINNet>(c); }},
      {"grconvnet", [](const ModelConfig& c) { return std::make_shared<GRConvNet>(c); }},
      {"ggcnn", [](const ModelConfig& c) { return std::make_shared<GGCNN>(c); }},
      {"rginnet",
       [](const ModelConfig& c) {
         return std::make_shared<RGINNet>(c, RGINNetOptions{c.vqvae, c.decoder_init != "vqvae"});
       }},
  };
  return table;
}
}  // namespace

std::vector<std::string> grasp_architectures() {
  std::vector<std::string> names;
  for (const auto& [n, b] : builders()) names.push_back(n);
  return names;
}

std::shared_ptr<GraspModel> make_model(const ModelConfig& config) {
  auto it = builders().find(config.arch);
  GRASP_CHECK(it != builders().end(), "model: unknown architecture '", config.arch, "' (known: ", grasp_architectures(), ")");
  return it->second(config);
}

}  // namespace grasp::nn
