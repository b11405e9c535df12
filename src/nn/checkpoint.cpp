// Checkpoint writing and reading with strict, named error reports.
#include "nn/checkpoint.h"

#include <nlohmann/json.hpp>
#include <sstream>

#include "common/check.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"

namespace grasp::nn {

namespace {
constexpr const char* kFormat = "ginnet.cpp/checkpoint-1";
}

std::string model_config_json(const ModelConfig& c) {
  return nlohmann::json{{"arch", c.arch},
                        {"input_channels", c.input_channels},
                        {"channel_size", c.channel_size},
                        {"dropout", c.dropout},
                        {"dropout_prob", c.dropout_prob}}
      .dump();
}

ModelConfig model_config_from_json(const std::string& text, const std::string& source) {
  try {
    const auto j = nlohmann::json::parse(text);
    ModelConfig c;
    c.arch = j.at("arch").get<std::string>();
    c.input_channels = j.at("input_channels").get<int>();
    c.channel_size = j.at("channel_size").get<int>();
    c.dropout = j.value("dropout", true);
    c.dropout_prob = j.value("dropout_prob", 0.1f);
    return c;
  } catch (const std::exception& e) {
    GRASP_FAIL(source, ": invalid model metadata (", e.what(), ")");
  }
}

void save_checkpoint(const std::filesystem::path& path, const GraspModel& model, const Optimizer* optimizer,
                     const CheckpointMeta& meta) {
  SafeTensorsFile file;
  file.tensors = stored_state(model);
  if (optimizer)
    for (auto& [k, v] : optimizer->state_dict("optim.")) file.tensors.emplace(k, std::move(v));
  std::ostringstream rng;
  rng << generator();
  file.metadata["format"] = kFormat;
  file.metadata["model"] = model_config_json(meta.model);
  file.metadata["step"] = std::to_string(meta.step);
  file.metadata["epoch"] = std::to_string(meta.epoch);
  file.metadata["config"] = meta.config_yaml;
  file.metadata["extra"] = meta.extra_json;
  file.metadata["generator"] = rng.str();
  if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
  write_safetensors(path, file);
}

std::optional<CheckpointMeta> read_checkpoint_meta(const SafeTensorsFile& file) {
  auto it = file.metadata.find("format");
  if (it == file.metadata.end() || it->second != kFormat) return std::nullopt;
  CheckpointMeta m;
  auto get = [&](const char* key) {
    auto f = file.metadata.find(key);
    GRASP_CHECK(f != file.metadata.end(), file.source, ": checkpoint metadata lacks '", key, "'");
    return f->second;
  };
  m.model = model_config_from_json(get("model"), file.source);
  m.step = std::stoll(get("step"));
  m.epoch = std::stoll(get("epoch"));
  m.config_yaml = get("config");
  m.extra_json = get("extra");
  return m;
}

std::string architecture_from_keys(const std::vector<std::string>& keys) {
  auto any_prefix = [&](const std::string& prefix) {
    for (const auto& k : keys)
      if (k.rfind(prefix, 0) == 0) return true;
    return false;
  };
  if (any_prefix("ginnet.")) return "rginnet";
  if (any_prefix("inception1.")) return "ginnet";
  if (any_prefix("res1.")) return "grconvnet";
  if (any_prefix("convt1.")) return "ggcnn";
  return "";
}

std::shared_ptr<GraspModel> load_model(const std::filesystem::path& path, const ModelOverrides& o,
                                       CheckpointMeta* meta_out) {
  const SafeTensorsFile file = read_safetensors(path);
  ModelConfig c;
  if (auto meta = read_checkpoint_meta(file)) {
    c = meta->model;
    if (meta_out) *meta_out = *meta;
  } else {
    // A foreign state dict: take what the weights tell (RGI-NNet keeps GI-NNet under "ginnet.").
    std::vector<std::string> keys;
    for (const auto& [name, t] : file.tensors) keys.push_back(name);
    if (const std::string arch = architecture_from_keys(keys); !arch.empty()) c.arch = arch;
    const std::string conv1 = file.contains("conv1.weight")          ? "conv1.weight"
                              : file.contains("ginnet.conv1.weight") ? "ginnet.conv1.weight"
                                                                     : "";
    if (!conv1.empty() && file.at(conv1).shape.size() == 4) {
      c.channel_size = static_cast<int>(file.at(conv1).shape[0]);
      c.input_channels = static_cast<int>(file.at(conv1).shape[1]);
    }
    if (meta_out) meta_out->model = c;
  }
  if (o.arch) c.arch = *o.arch;
  if (o.channel_size) c.channel_size = *o.channel_size;
  if (o.input_channels) c.input_channels = *o.input_channels;
  auto model = make_model(c);
  std::map<std::string, ag::Tensor> state;
  for (const auto& [name, t] : file.tensors)
    if (name.rfind("optim.", 0) != 0) state.emplace(name, to_tensor(t));
  try {
    model->load_state_dict(state, /*strict=*/true);
  } catch (const Error& e) {
    GRASP_FAIL(path.string(), ": does not fit architecture '", c.arch, "' (channel size ", c.channel_size,
               ", input channels ", c.input_channels, "): ", e.what());
  }
  if (meta_out) meta_out->model = c;
  return model;
}

void restore_generator(const SafeTensorsFile& file) {
  auto it = file.metadata.find("generator");
  if (it == file.metadata.end()) return;
  std::istringstream in(it->second);
  in >> generator();
  GRASP_CHECK(!in.fail(), file.source, ": corrupt generator state in metadata");
}

void load_optimizer_state(const std::filesystem::path& path, Optimizer& optimizer) {
  const SafeTensorsFile file = read_safetensors(path);
  optimizer.load_state_dict(file, "optim.");
  restore_generator(file);
}

}  // namespace grasp::nn
