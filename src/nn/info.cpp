// Traced model summaries: which layers run, their output shapes and parameter counts.
#include "nn/info.h"

#include <algorithm>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/check.h"
#include "common/safetensors.h"
#include "torch/torch_file.h"
#include "nn/checkpoint.h"
#include "nn/layers.h"
#include "nn/models/factory.h"
#include "nn/models/vqvae.h"

namespace grasp::nn {

NamedTensors trainable_parameters(const Module& module) {
  NamedTensors out;
  for (auto& [name, p] : module.named_parameters())
    if (p.requires_grad()) out.emplace_back(name, p);
  return out;
}

int64_t num_trainable_parameters(const Module& module) {
  int64_t n = 0;
  for (auto& [name, p] : trainable_parameters(module)) n += p.numel();
  return n;
}

int default_input_channels(const std::string& arch) {
  if (arch == "ggcnn") return 1;
  if (arch == "vqvae" || arch == "rginnet") return 3;
  return 4;
}

std::vector<std::string> info_architectures() {
  std::vector<std::string> names = grasp_architectures();
  names.push_back("vqvae");
  std::sort(names.begin(), names.end());
  return names;
}

namespace {

// Layers reached from the root through non-Layer modules only are the ones a trace records at
// depth 0, under their local name; map that name to the full dotted path (empty when ambiguous).
void find_top_layers(const Module& m, const std::string& prefix, std::map<std::string, std::pair<std::string, const Module*>>* out) {
  for (const auto& [name, child] : m.children()) {
    if (dynamic_cast<const Layer*>(child.get())) {
      auto [it, inserted] = out->emplace(name, std::make_pair(prefix + name, child.get()));
      if (!inserted) it->second = {"", nullptr};
    } else {
      find_top_layers(*child, prefix + name + ".", out);
    }
  }
}

std::vector<std::string> split_path(const std::string& path) {
  std::vector<std::string> parts;
  std::stringstream ss(path);
  for (std::string p; std::getline(ss, p, '.');) parts.push_back(p);
  return parts;
}

LayerInfo resolve(const TraceEntry& e, const std::map<std::string, std::pair<std::string, const Module*>>& top) {
  LayerInfo info{e.path, e.describe.substr(0, e.describe.find('(')), e.describe, e.output_shape, e.parameters,
                 e.parameters, e.depth};
  const auto parts = split_path(e.path);
  auto it = parts.empty() ? top.end() : top.find(parts[0]);
  if (it == top.end() || !it->second.second) return info;
  const Module* m = it->second.second;
  std::string name = it->second.first;
  for (size_t i = 1; i < parts.size() && m; ++i) {
    const Module* next = nullptr;
    for (const auto& [n, child] : m->children())
      if (n == parts[i]) next = child.get();
    m = next;
    name += "." + parts[i];
  }
  if (!m) return info;
  info.name = name;
  info.type = m->type_name();
  info.trainable_params = num_trainable_parameters(*m);
  return info;
}

// Trace entries are recorded when a call returns (children before parents); put parents first.
std::vector<LayerInfo> parents_first(const std::vector<LayerInfo>& post_order) {
  std::vector<std::vector<LayerInfo>> stack;
  for (const auto& e : post_order) {
    std::vector<std::vector<LayerInfo>> inner;
    while (!stack.empty() && stack.back().front().depth > e.depth) {
      inner.push_back(std::move(stack.back()));
      stack.pop_back();
    }
    std::vector<LayerInfo> tree{e};
    for (auto it = inner.rbegin(); it != inner.rend(); ++it) tree.insert(tree.end(), it->begin(), it->end());
    stack.push_back(std::move(tree));
  }
  std::vector<LayerInfo> out;
  for (auto& t : stack) out.insert(out.end(), t.begin(), t.end());
  return out;
}

std::string shape_text(const Shape& s) { return str_cat(s); }

std::string frozen_note(const LayerInfo& l) {
  if (l.trainable_params == l.params) return "";
  if (l.trainable_params == 0) return " (frozen)";
  return " (frozen " + std::to_string(l.params - l.trainable_params) + ")";
}

}  // namespace

namespace {

// The VQ-VAE, or the grasp model, of InfoOptions: built fresh, or loaded from the checkpoint.
std::shared_ptr<Module> build_for_info(const InfoOptions& o, std::string* arch, int* channels) {
  if (!o.checkpoint.empty()) {
    const SafeTensorsFile file = read_tensor_file(o.checkpoint);  // safetensors or a PyTorch file
    const auto meta = read_checkpoint_meta(file);
    const bool is_vqvae = meta ? meta->model.arch == "vqvae" : file.contains("_encoder._conv_1.weight");
    if (is_vqvae) {
      auto vq = load_vqvae(file);
      *arch = "vqvae";
      *channels = vq->config.in_channels;
      return vq;
    }
    ModelOverrides overrides;
    if (!o.arch.empty()) overrides.arch = o.arch;
    auto gm = load_model(file, overrides);
    *arch = gm->config.arch;
    *channels = gm->config.input_channels;
    return gm;
  }
  const auto known = info_architectures();
  GRASP_CHECK(std::find(known.begin(), known.end(), o.arch) != known.end(), "info: unknown architecture '", o.arch,
              "' (known: ", known, ")");
  *arch = o.arch;
  *channels = o.input_channels > 0 ? o.input_channels : default_input_channels(o.arch);
  if (o.arch == "vqvae") {
    VQVAEConfig c;
    c.in_channels = *channels;
    return std::make_shared<VQVAE>(c);
  }
  ModelConfig c;
  c.arch = o.arch;
  c.input_channels = *channels;
  c.channel_size = o.channel_size;
  return make_model(c);
}

}  // namespace

ModelInfo model_info(const InfoOptions& o) {
  GRASP_CHECK(o.input_size > 0 && o.channel_size > 0 && o.input_channels >= 0 && o.max_depth >= 0,
              "info: expected positive input size and channel size, got ", o.input_size, " and ", o.channel_size);
  GRASP_CHECK(!o.arch.empty() || !o.checkpoint.empty(), "info: expected --arch or --checkpoint, got neither");
  ModelInfo info;
  int channels = 0;
  const std::shared_ptr<Module> model = build_for_info(o, &info.arch, &channels);
  info.input_shape = {1, channels, o.input_size, o.input_size};
  const Tensor x = Tensor::zeros(info.input_shape);  // [1, C, S, S]

  std::vector<TraceEntry> entries;
  {
    ag::NoGradGuard no_grad;
    LayerTrace trace;
    model->eval();
    if (auto* vq = dynamic_cast<VQVAE*>(model.get())) {
      VQVAEOutput out = vq->forward(x);
      info.outputs = {{"reconstruction", out.reconstruction.shape()}};
    } else {
      GraspOutput out = dynamic_cast<GraspModel&>(*model).forward(x);
      info.outputs = {{"pos", out.pos.shape()}, {"cos", out.cos.shape()}, {"sin", out.sin.shape()}, {"width", out.width.shape()}};
    }
    entries = trace.entries;
  }
  std::map<std::string, std::pair<std::string, const Module*>> top;
  find_top_layers(*model, "", &top);
  std::vector<LayerInfo> layers;
  for (const auto& e : entries)
    if (e.depth <= o.max_depth) layers.push_back(resolve(e, top));
  info.layers = parents_first(layers);
  info.total_params = num_trainable_parameters(*model);
  info.frozen_params = model->num_parameters() - info.total_params;
  return info;
}

std::string format_table(const ModelInfo& info) {
  size_t wn = 4, wl = 5, ws = 12;
  auto indent = [](const LayerInfo& l) { return std::string(2 * static_cast<size_t>(l.depth), ' '); };
  for (const auto& l : info.layers) {
    wn = std::max(wn, indent(l).size() + l.name.size());
    wl = std::max(wl, l.layer.size());
    ws = std::max(ws, shape_text(l.output_shape).size());
  }
  std::ostringstream os;
  auto pad = [](std::string s, size_t w) { return s + std::string(w > s.size() ? w - s.size() : 0, ' '); };
  os << info.arch << ": input " << shape_text(info.input_shape) << "\n";
  os << pad("name", wn) << "  " << pad("layer", wl) << "  " << pad("output shape", ws) << "  parameters\n";
  for (const auto& l : info.layers)
    os << pad(indent(l) + l.name, wn) << "  " << pad(l.layer, wl) << "  " << pad(shape_text(l.output_shape), ws) << "  "
       << l.params << frozen_note(l) << "\n";
  for (const auto& [name, shape] : info.outputs) os << "output " << name << ": " << shape_text(shape) << "\n";
  os << "trainable parameters: " << info.total_params << "\n";
  if (info.frozen_params > 0) os << "frozen parameters: " << info.frozen_params << "\n";
  return os.str();
}

std::string format_json(const ModelInfo& info) {
  nlohmann::json j;
  j["arch"] = info.arch;
  j["total_params"] = info.total_params;
  j["frozen_params"] = info.frozen_params;
  j["input_shape"] = info.input_shape;
  j["outputs"] = nlohmann::json::object();
  for (const auto& [name, shape] : info.outputs) j["outputs"][name] = shape;
  j["layers"] = nlohmann::json::array();
  for (const auto& l : info.layers)
    j["layers"].push_back({{"name", l.name},
                           {"type", l.type},
                           {"layer", l.layer},
                           {"output_shape", l.output_shape},
                           {"params", l.params},
                           {"trainable_params", l.trainable_params},
                           {"depth", l.depth}});
  return j.dump(2);
}

}  // namespace grasp::nn
