// `grasp import-torch IN --out W.safetensors`: a torch.save file (no Python) as our safetensors, checked against its model.
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "cli/command.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "torch/torch_file.h"
#include "nn/checkpoint.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"

namespace {

using namespace grasp;
namespace fs = std::filesystem;

struct ImportArgs {
  std::string in, out, arch;
  int channel_size = 0, input_channels = 0;
  bool no_verify = false;
};

std::string with_commas(int64_t n) {
  std::string s = std::to_string(n);
  for (int i = static_cast<int>(s.size()) - 3; i > (n < 0 ? 1 : 0); i -= 3) s.insert(static_cast<size_t>(i), ",");
  return s;
}

// Builds the model the tensors name (or --arch) and loads them strictly; the model's description for the summary.
std::string verify(SafeTensorsFile& file, const ImportArgs& a, int64_t* parameters) {
  const char* hint = " (--no-verify writes the file anyway)";
  const bool vqvae = a.arch == "vqvae" || (a.arch.empty() && file.contains("_encoder._conv_1.weight"));
  nn::CheckpointMeta meta;
  std::string how = a.arch.empty() ? "guessed from the tensor names" : "as --arch gives";
  try {
    if (vqvae) {
      const auto model = nn::load_vqvae(file);
      meta.model.arch = "vqvae";
      meta.model.vqvae = model->config;
      meta.model.input_channels = model->config.in_channels;
      *parameters = model->num_parameters();
    } else {
      std::vector<std::string> keys;
      for (const auto& [name, t] : file.tensors) keys.push_back(name);
      GRASP_CHECK(!a.arch.empty() || !nn::architecture_from_keys(keys).empty(), file.source,
                  ": the tensor names fit no architecture this program knows (ginnet: inception1.*, grconvnet: res1.*, "
                  "ggcnn: convt1.*, rginnet: ginnet.*, vqvae: _encoder.*); give --arch", hint);
      nn::ModelOverrides o;
      if (!a.arch.empty()) o.arch = a.arch;
      if (a.channel_size > 0) o.channel_size = a.channel_size;
      if (a.input_channels > 0) o.input_channels = a.input_channels;
      const auto model = nn::load_model(file, o);
      meta.model = model->config;
      *parameters = model->num_parameters();
    }
  } catch (const RuntimeFailure&) {
    throw;
  } catch (const Error& e) {
    GRASP_FAIL(e.what(), hint);
  }
  meta.extra_json = nlohmann::json{{"imported_from", file.source}}.dump();
  nn::set_checkpoint_meta(file, meta);  // later loads need no --arch
  const nn::ModelConfig& c = meta.model;
  if (vqvae)
    return str_cat("architecture vqvae (", c.vqvae.in_channels, " input channels, ", c.vqvae.num_embeddings, " codes of ",
                   c.vqvae.embedding_dim, "), ", how, ": loads strictly");
  return str_cat("architecture ", c.arch, " (channel size ", c.channel_size, ", ", c.input_channels, " input channels), ",
                 how, ": loads strictly");
}

int run_import(const ImportArgs& a) {
  const auto t0 = std::chrono::steady_clock::now();
  std::error_code ec;
  GRASP_CHECK(!fs::equivalent(a.in, a.out, ec), "--out: expected a file other than the input, got '", a.out, "'");
  const TorchFile torch = read_torch_file(a.in);
  SafeTensorsFile file = to_safetensors(torch);

  std::map<std::string, size_t> by_dtype;
  int64_t parameters = 0;
  for (const auto& [name, t] : torch.tensors) {
    ++by_dtype[t.dtype];
    if (torch.parameters.count(name)) parameters += t.numel();
  }
  std::string dtypes;
  for (const auto& [d, n] : by_dtype) dtypes += (dtypes.empty() ? "" : ", ") + std::to_string(n) + " " + d;
  const std::string what = torch.root == "state dict" ? "a state dict" : "a pickled " + torch.root;
  std::printf("import-torch: %s: PyTorch %s, %s: %zu tensors (%s)\n", a.in.c_str(), torch.container.c_str(),
              what.c_str(), torch.tensors.size(), dtypes.empty() ? "none" : dtypes.c_str());
  GRASP_CHECK(!torch.tensors.empty(), a.in, ": holds no tensors; nothing to import");

  std::string model_line = "architecture not checked (--no-verify)";
  if (!a.no_verify) model_line = verify(file, a, &parameters);
  write_safetensors(a.out, file);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("import-torch: %s, %s parameters\n", model_line.c_str(), with_commas(parameters).c_str());
  std::printf("import-torch: wrote %s (%s bytes) in %.2f s\n", a.out.c_str(),
              with_commas(static_cast<int64_t>(fs::file_size(a.out))).c_str(), seconds);
  return 0;
}

const bool registered = grasp::cli::register_command(
    {"import-torch",
     "Convert a PyTorch file (torch.save zip or legacy; a whole model or a state dict) to safetensors, without Python",
     [](CLI::App& sub) {
       auto a = std::make_shared<ImportArgs>();
       std::string archs;
       for (const auto& n : nn::grasp_architectures()) archs += n + ", ";
       sub.add_option("input", a->in, "The PyTorch file (nothing in it is executed)")->required()->check(CLI::ExistingFile);
       sub.add_option("--out", a->out, "Output safetensors file (written atomically)")->required();
       sub.add_option("--arch", a->arch, "Architecture to check against (" + archs + "vqvae); default: from the tensor names");
       sub.add_option("--channel-size", a->channel_size, "Channel size (default: from the weights)");
       sub.add_option("--input-channels", a->input_channels, "Input channels 1/3/4 (default: from the weights)");
       sub.add_flag("--no-verify", a->no_verify, "Write the tensors without checking that they load as a model");
       return [a] { return run_import(*a); };
     }});

}  // namespace
