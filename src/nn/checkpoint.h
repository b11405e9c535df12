// Checkpoints: model state, optimizer state and metadata (architecture, options, step, config) in one safetensors file.
#pragma once
#include <filesystem>
#include <memory>
#include <optional>
#include <string>

#include "nn/models/grasp_model.h"
#include "nn/models/vqvae.h"
#include "nn/optim.h"

namespace grasp::nn {

struct CheckpointMeta {
  ModelConfig model;           // architecture and options (metadata "model")
  int64_t step = 0;            // optimizer steps taken
  int64_t epoch = 0;           // completed epochs
  std::string config_yaml;     // the resolved run configuration (metadata "config")
  std::string extra_json = "{}";  // anything else (metrics, split ids file, ...) (metadata "extra")
  std::string grasp_version;      // read back: the grasp that wrote the file ("" for older files); set on write
};

// Writes model tensors under their state-dict names, the optimizer state under "optim.", the
// nn::generator() state and the metadata; atomically (temporary file, fsync, rename). `training_state`:
// more tensors only a resume reads (names under "optim.", e.g. a training hook's).
void save_checkpoint(const std::filesystem::path& path, const Module& model, const Optimizer* optimizer,
                     const CheckpointMeta& meta, const std::map<std::string, StoredTensor>* training_state = nullptr);

// Metadata of a checkpoint written here; std::nullopt for foreign files (e.g. converted PyTorch weights).
std::optional<CheckpointMeta> read_checkpoint_meta(const SafeTensorsFile& file);
// Sets the metadata save_checkpoint writes (format, model, step, epoch, config, extra) in `file`.
void set_checkpoint_meta(SafeTensorsFile& file, const CheckpointMeta& meta);

// Options the user gave on the command line; unset fields come from the file's metadata, else
// from the weights themselves (architecture from the key names, input channels and channel size
// from conv1.weight), else defaults.
struct ModelOverrides {
  std::optional<std::string> arch;
  std::optional<int> channel_size;
  std::optional<int> input_channels;
};

// The architecture a foreign state dict's parameter names point to ("ginnet.*" rginnet,
// "inception1.*" ginnet, "res1.*" grconvnet, "convt1.*" ggcnn); empty when none matches.
std::string architecture_from_keys(const std::vector<std::string>& keys);

// Builds the model described by a checkpoint (or by the overrides) and loads its weights strictly.
// `path` is a safetensors file or a PyTorch file (zip archive or legacy torch.save stream, told by its
// first bytes; torch/torch_file.h): both give named tensors, the rest is the same.
std::shared_ptr<GraspModel> load_model(const std::filesystem::path& path, const ModelOverrides& overrides = {},
                                       CheckpointMeta* meta_out = nullptr);
std::shared_ptr<GraspModel> load_model(const SafeTensorsFile& file, const ModelOverrides& overrides = {},
                                       CheckpointMeta* meta_out = nullptr);

// The VQ-VAE settings of a VQ-VAE checkpoint: a file written by `grasp train` with model.arch vqvae
// (from its metadata), or a PyTorch VQ-VAE state dict (`_encoder.*` keys; shape from the tensors,
// quantiser settings the reference's). Throws naming the file when it is neither (e.g. a grasp model).
VQVAEConfig read_vqvae_config(const SafeTensorsFile& file);
// The VQ-VAE of such a file (safetensors or PyTorch), its weights and codebook loaded strictly.
std::shared_ptr<VQVAE> load_vqvae(const std::filesystem::path& path);
std::shared_ptr<VQVAE> load_vqvae(const SafeTensorsFile& file);

// Restores optimizer state and the generator from a checkpoint written by save_checkpoint.
void load_optimizer_state(const std::filesystem::path& path, Optimizer& optimizer);
void restore_generator(const SafeTensorsFile& file);

std::string model_config_json(const ModelConfig& config);
ModelConfig model_config_from_json(const std::string& json, const std::string& source);

}  // namespace grasp::nn
