// Converting between modules / tensors and safetensors files (PyTorch state-dict names).
#pragma once
#include <filesystem>
#include <map>

#include "common/safetensors.h"
#include "nn/module.h"

namespace grasp::nn {

ag::Tensor to_tensor(const StoredTensor& stored);  // any numeric dtype -> float32 tensor
StoredTensor to_stored(const ag::Tensor& t, bool as_int64 = false);

// All tensors of a file whose name starts with `prefix` (prefix removed), as float tensors.
std::map<std::string, ag::Tensor> tensors_with_prefix(const SafeTensorsFile& file, const std::string& prefix = "");
// A VQ-VAE state dict: the tensors under "vqvae." when any key has that prefix (an RGI-NNet file),
// else every tensor; "optim." keys left out.
std::map<std::string, ag::Tensor> vqvae_state(const SafeTensorsFile& file);

// Loads model weights (state-dict names) from a safetensors file, strict by default; keys under
// "optim." and the file's metadata are ignored. Throws naming the file and every mismatch.
LoadReport load_weights(Module& model, const std::filesystem::path& path, bool strict = true);

// The module's state dict as stored tensors (integer buffers as I64), for writing.
std::map<std::string, StoredTensor> stored_state(const Module& model, const std::string& prefix = "");

}  // namespace grasp::nn
