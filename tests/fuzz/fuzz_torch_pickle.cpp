// Fuzzes the PyTorch reader: whole torch.save files (zip, legacy) and bare pickles through the inert machine and the state walk.
#include <cstdint>
#include <map>
#include <vector>

#include "common/check.h"
#include "torch/pickle.h"
#include "common/safetensors.h"
#include "torch/torch_file.h"
#include "torch/torch_state.h"
#include "fuzz/fuzz_util.h"

namespace {

using namespace grasp;

// Every accepted tensor holds exactly numel x element-size bytes.
void check_tensors(const std::map<std::string, StoredTensor>& tensors) {
  for (const auto& [name, t] : tensors)
    if (static_cast<int64_t>(t.bytes.size()) != t.numel() * dtype_size(t.dtype)) fuzz::fail("tensor bytes != numel x size:", name);
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (looks_like_torch_file(data, size)) {
    TorchFile f;
    try {
      f = parse_torch_file(std::vector<uint8_t>(data, data + size), "fuzz.pt");
    } catch (const Error&) {
      return 0;  // refused with a message: the expected outcome for bad bytes
    }
    check_tensors(f.tensors);
    // What was accepted writes as safetensors and reads back unchanged.
    const SafeTensorsFile again = parse_safetensors(serialize_safetensors(to_safetensors(f)), "roundtrip");
    for (const auto& [name, t] : f.tensors)
      if (again.at(name).bytes != t.bytes || again.at(name).shape != t.shape) fuzz::fail("round trip differs for", name);
    return 0;
  }
  // A bare pickle (a data.pkl): each storage it declares is a zero-filled buffer of its size (capped).
  try {
    const pickle::Pickle p = pickle::parse(data, size, "fuzz.pkl");
    if (p.end > size || p.root >= p.values.size()) fuzz::fail("pickle: end or root out of range");
    if (pickle::repr(p, p.root).size() > 1000) fuzz::fail("repr longer than its bound");
    const auto storages = torch_storages(p);
    std::map<std::string, std::vector<uint8_t>> buffers;
    const TorchStorageBytes bytes = [&](const TorchStorage& s) {
      const uint64_t n = static_cast<uint64_t>(s.numel) * static_cast<uint64_t>(s.element_size);
      GRASP_CHECK(n <= (1u << 20), "fuzz: storage of ", n, " bytes (capped at 1 MiB here)");
      auto& b = buffers[s.key];
      b.assign(static_cast<size_t>(n) + 1, 0);  // +1: a valid pointer also for an empty storage
      return b.data();
    };
    check_tensors(torch_state_dict(p, storages, bytes, uint64_t{1} << 22).tensors);
  } catch (const Error&) {
  }
  return 0;
}
