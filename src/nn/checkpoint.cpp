// Checkpoint writing and reading with strict, named error reports.
#include "nn/checkpoint.h"

#include <nlohmann/json.hpp>
#include <sstream>

#include "common/check.h"
#include "torch/torch_file.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"

namespace grasp::nn {

namespace {
constexpr const char* kFormat = "ginnet.cpp/checkpoint-1";
}

std::string model_config_json(const ModelConfig& c) {
  nlohmann::json j{{"arch", c.arch},
                   {"input_channels", c.input_channels},
                   {"channel_size", c.channel_size},
                   {"dropout", c.dropout},
                   {"dropout_prob", c.dropout_prob}};
  if (c.uses_vqvae()) {
    const VQVAEConfig& v = c.vqvae;
    j["vqvae"] = {{"in_channels", v.in_channels},       {"num_hiddens", v.num_hiddens},
                  {"num_residual_hiddens", v.num_residual_hiddens}, {"num_residual_layers", v.num_residual_layers},
                  {"embedding_dim", v.embedding_dim},   {"num_embeddings", v.num_embeddings},
                  {"commitment_cost", v.commitment_cost}, {"decay", v.decay},
                  {"epsilon", v.epsilon},               {"data_variance", v.data_variance}};
  }
  if (c.arch == "rginnet") {
    j["vqvae_checkpoint"] = c.vqvae_checkpoint;
    j["decoder_init"] = c.decoder_init;
  }
  return j.dump();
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
    if (j.contains("vqvae")) {
      const auto& v = j.at("vqvae");
      c.vqvae.in_channels = v.at("in_channels");
      c.vqvae.num_hiddens = v.at("num_hiddens");
      c.vqvae.num_residual_hiddens = v.at("num_residual_hiddens");
      c.vqvae.num_residual_layers = v.at("num_residual_layers");
      c.vqvae.embedding_dim = v.at("embedding_dim");
      c.vqvae.num_embeddings = v.at("num_embeddings");
      c.vqvae.commitment_cost = v.at("commitment_cost");
      c.vqvae.decay = v.at("decay");
      c.vqvae.epsilon = v.at("epsilon");
      c.vqvae.data_variance = v.value("data_variance", 1.f);
    }
    c.vqvae_checkpoint = j.value("vqvae_checkpoint", "");
    c.decoder_init = j.value("decoder_init", "reinit");
    return c;
  } catch (const std::exception& e) {
    GRASP_FAIL(source, ": invalid model metadata (", e.what(), ")");
  }
}

void save_checkpoint(const std::filesystem::path& path, const Module& model, const Optimizer* optimizer,
                     const CheckpointMeta& meta, const std::map<std::string, StoredTensor>* training_state) {
  SafeTensorsFile file;
  file.tensors = stored_state(model);
  if (optimizer)
    for (auto& [k, v] : optimizer->state_dict("optim.")) file.tensors.emplace(k, std::move(v));
  if (training_state)
    for (const auto& [k, v] : *training_state) {
      GRASP_CHECK(k.rfind("optim.", 0) == 0 && !file.tensors.count(k), "save_checkpoint: expected training state "
                  "under 'optim.' not named by the optimizer, got '", k, "'");
      file.tensors.emplace(k, v);
    }
  std::ostringstream rng;
  rng << generator();
  set_checkpoint_meta(file, meta);
  file.metadata["generator"] = rng.str();
  if (!path.parent_path().empty()) std::filesystem::create_directories(path.parent_path());
  write_safetensors(path, file);
}

void set_checkpoint_meta(SafeTensorsFile& file, const CheckpointMeta& meta) {
  file.metadata["format"] = kFormat;
  file.metadata["model"] = model_config_json(meta.model);
  file.metadata["step"] = std::to_string(meta.step);
  file.metadata["epoch"] = std::to_string(meta.epoch);
  file.metadata["config"] = meta.config_yaml;
  file.metadata["extra"] = meta.extra_json;
  file.metadata["grasp_version"] = GRASP_VERSION;  // the writer, whatever meta says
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
  if (auto v = file.metadata.find("grasp_version"); v != file.metadata.end()) m.grasp_version = v->second;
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
  return load_model(read_tensor_file(path), o, meta_out);
}

std::shared_ptr<GraspModel> load_model(const SafeTensorsFile& file, const ModelOverrides& o, CheckpointMeta* meta_out) {
  ModelConfig c;
  std::string file_arch, told_by;  // the architecture the file itself names, and how
  if (auto meta = read_checkpoint_meta(file)) {
    c = meta->model;
    file_arch = meta->model.arch;
    told_by = "its metadata";
    if (meta_out) *meta_out = *meta;
  } else {
    // A foreign state dict: take what the weights tell (RGI-NNet keeps GI-NNet under "ginnet.").
    std::vector<std::string> keys;
    for (const auto& [name, t] : file.tensors) keys.push_back(name);
    if (const std::string arch = architecture_from_keys(keys); !arch.empty()) c.arch = file_arch = arch;
    else if (file.contains("_encoder._conv_1.weight")) file_arch = "vqvae";
    told_by = "its parameter names";
    const std::string conv1 = file.contains("conv1.weight")          ? "conv1.weight"
                              : file.contains("ginnet.conv1.weight") ? "ginnet.conv1.weight"
                                                                     : "";
    if (!conv1.empty() && file.at(conv1).shape.size() == 4) {
      c.channel_size = static_cast<int>(file.at(conv1).shape[0]);
      c.input_channels = static_cast<int>(file.at(conv1).shape[1]);
    }
    if (meta_out) meta_out->model = c;
  }
  GRASP_CHECK(file_arch != "vqvae", file.source, ": is a VQ-VAE (it reconstructs images and predicts no grasps): ",
              "use grasp reconstruct --checkpoint ", file.source, ", or train an rginnet on it (model.vqvae_checkpoint)");
  GRASP_CHECK(!o.arch || file_arch.empty() || *o.arch == file_arch, file.source, ": holds a '", file_arch, "' model (",
              told_by, "), not a '", o.arch.value_or(""), "' one: leave --arch out, the file says its architecture");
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
    GRASP_FAIL(file.source, ": does not fit architecture '", c.arch, "' (channel size ", c.channel_size,
               ", input channels ", c.input_channels, "): ", e.what());
  }
  if (meta_out) meta_out->model = c;
  return model;
}

VQVAEConfig read_vqvae_config(const SafeTensorsFile& file) {
  if (auto meta = read_checkpoint_meta(file)) {
    GRASP_CHECK(meta->model.arch == "vqvae", file.source, ": expected a VQ-VAE checkpoint (model.arch vqvae), got a '",
                meta->model.arch, "' checkpoint");
    return meta->model.vqvae;
  }
  const char* key = file.contains("_encoder._conv_1.weight") ? "_encoder._conv_1.weight"
                    : file.contains("vqvae._encoder._conv_1.weight") ? "vqvae._encoder._conv_1.weight"
                                                                      : nullptr;
  GRASP_CHECK(key != nullptr, file.source,
              ": expected a VQ-VAE checkpoint (a grasp train vqvae run, or a state dict with _encoder.* keys), got "
              "neither");
  const std::string prefix = std::string(key).substr(0, std::string(key).find("_encoder"));
  auto dims = [&](const std::string& name) {
    GRASP_CHECK(file.contains(prefix + name) && file.at(prefix + name).shape.size() >= 2, file.source,
                ": expected the VQ-VAE tensor ", prefix + name, ", got none");
    return file.at(prefix + name).shape;
  };
  VQVAEConfig c;
  c.in_channels = static_cast<int>(dims("_encoder._conv_1.weight")[1]);
  c.num_hiddens = static_cast<int>(dims("_encoder._conv_2.weight")[0]);
  c.num_residual_hiddens = static_cast<int>(dims("_encoder._residual_stack._layers.0._block.1.weight")[0]);
  int layers = 0;
  while (file.contains(prefix + "_encoder._residual_stack._layers." + std::to_string(layers) + "._block.1.weight")) ++layers;
  c.num_residual_layers = layers;
  const auto codebook = dims("_vq_vae._embedding.weight");
  c.num_embeddings = static_cast<int>(codebook[0]);
  c.embedding_dim = static_cast<int>(codebook[1]);
  return c;
}

std::shared_ptr<VQVAE> load_vqvae(const std::filesystem::path& path) { return load_vqvae(read_tensor_file(path)); }

std::shared_ptr<VQVAE> load_vqvae(const SafeTensorsFile& file) {
  auto vqvae = std::make_shared<VQVAE>(read_vqvae_config(file));
  try {
    vqvae->load_state_dict(vqvae_state(file), /*strict=*/true);
  } catch (const Error& e) {
    GRASP_FAIL(file.source, ": does not fit its VQ-VAE settings: ", e.what());
  }
  return vqvae;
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
