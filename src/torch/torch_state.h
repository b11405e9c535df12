// From an unpickled torch.save object to a state dict: modules walked, tensors rebuilt from their storages.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <set>
#include <string>

#include "torch/pickle.h"
#include "common/safetensors.h"

namespace grasp {

// A storage the pickle names by persistent id: ('storage', torch.FloatStorage, key, location, numel)
// in the zip archive, with a sixth item (view_metadata, None or (view_key, offset, numel)) in the legacy stream.
struct TorchStorage {
  std::string key;
  std::string type;       // the allowlisted global: "torch.FloatStorage"
  std::string dtype;      // its safetensors dtype ("F32"); "" for a known type we do not read (complex, quantised)
  int64_t element_size = 0;
  int64_t numel = 0;      // elements
  std::string location;   // "cpu", "cuda:0", ...: ignored, every storage is read on the CPU
};

// Every storage the pickle declares, by key. Throws grasp::Error for a malformed storage id, a storage
// type outside the allowlist (torch.*Storage: Float, Double, Half, BFloat16, Long, Int, Short, Char,
// Byte, Bool, Untyped; complex and quantised ones are known but not read), or a key declared twice
// with different types or sizes.
std::map<std::string, TorchStorage> torch_storages(const pickle::Pickle& p);

// A declared storage's bytes (exactly numel * element_size of them; the container checks that).
using TorchStorageBytes = std::function<const uint8_t*(const TorchStorage&)>;

struct TorchStateDict {
  std::map<std::string, StoredTensor> tensors;  // dotted state-dict name -> contiguous little-endian copy
  std::set<std::string> parameters;             // the names that are parameters (a module's _parameters)
  std::string root;  // the pickled module's class ("inference.models.GINNet.GenerativeInceptionNN") or "state dict"
};

// The state dict of `p`'s root: a pickled nn.Module (its __dict__'s _parameters and _buffers, then
// _modules recursively, names dotted as state_dict() makes them; None entries and non-persistent
// buffers skipped), or a state dict (a dict of name -> tensor), also inside {'state_dict': ...},
// {'model_state_dict': ...} or {'model': ...}. A tensor is a call record of
// torch._utils._rebuild_tensor_v2 / _rebuild_tensor, possibly wrapped in _rebuild_parameter(_with_state)
// or torch._tensor._rebuild_from_type_v2: these are interpreted here, nothing is called. Views with any
// non-negative strides become contiguous copies. Throws grasp::Error (naming p.source and the tensor)
// for anything else where a tensor should be (another global's call or instance, named), a size or
// stride that is not a tuple of non-negative integers, a tensor reaching beyond its storage, a view
// with more elements than its storage (an expand: refused, it could multiply memory), a dtype we do
// not read, modules nested deeper than 64 levels, submodules shared into more paths than twice the
// pickle's size, a tensor named __metadata__ (safetensors' reserved key), or tensors totalling more
// than `max_bytes`.
TorchStateDict torch_state_dict(const pickle::Pickle& p, const std::map<std::string, TorchStorage>& storages,
                                const TorchStorageBytes& bytes, uint64_t max_bytes);

}  // namespace grasp
