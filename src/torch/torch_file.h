// PyTorch files read without Python: torch.save's zip archive and its legacy stream, tensors only.
#pragma once
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "common/safetensors.h"

namespace grasp {

struct TorchFile {
  std::map<std::string, StoredTensor> tensors;  // state-dict name -> contiguous little-endian copy
  std::set<std::string> parameters;             // the names that are parameters (a module's _parameters)
  std::string container;  // "zip archive" | "legacy stream"
  std::string root;       // the pickled module's class, or "state dict"
  std::string source;     // the path it was read from
};

// True when the bytes start like torch.save output: a zip local header "PK\3\4", or a pickle
// (PROTO, an optional FRAME) of the legacy magic number 0x1950a86a20f9469cfc6c.
bool looks_like_torch_file(const uint8_t* data, size_t size);

// Reads a whole torch.save file: the zip archive (PyTorch >= 1.6: <folder>/data.pkl with the storages
// as <folder>/data/<key>, stored entries) or the legacy stream (the pickles of the magic number, the
// protocol version 1001, the system info, the object and the storage keys; then per key an 8-byte
// little-endian element count and the raw data). The object pickle runs on the inert pickle machine
// (torch/pickle.h) and its state dict is taken as torch_state_dict describes; storages at any location
// (cuda:0 ...) load on the CPU. Every error is a grasp::Error naming the file: not a PyTorch file, a
// truncated or corrupt container, a storage whose data is shorter or longer than declared, big-endian
// data, and the pickle's and the state walk's own errors. Tensors may total at most 4x the file size
// (+1 MiB).
TorchFile parse_torch_file(const std::vector<uint8_t>& bytes, const std::string& source);
TorchFile read_torch_file(const std::filesystem::path& path);

// The tensors as a safetensors file: the same names, dtypes, shapes and bytes; metadata "source" (the
// path), "class" (the module's class without its module path, or "state dict") and "container".
SafeTensorsFile to_safetensors(const TorchFile& file);

// A weights file of either kind, told apart by its first bytes: a PyTorch file (as to_safetensors
// gives it), else a safetensors file (read_safetensors).
SafeTensorsFile read_tensor_file(const std::filesystem::path& path);

}  // namespace grasp
