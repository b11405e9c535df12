// Fuzzes parse_safetensors (checkpoint bytes) plus the float conversion and a serialize/parse round trip.
#include <cstdint>

#include "common/check.h"
#include "common/safetensors.h"
#include "fuzz/fuzz_util.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace grasp;
  SafeTensorsFile file;
  try {
    file = parse_safetensors(std::vector<uint8_t>(data, data + size), "fuzz.safetensors");
  } catch (const Error&) {
    return 0;  // rejected with a message: the expected outcome for bad bytes
  }
  for (const auto& [name, t] : file.tensors) {
    try {
      const std::vector<double> v = t.to_f64();
      if (static_cast<int64_t>(v.size()) != t.numel()) fuzz::fail("to_f64 size != numel for", name);
    } catch (const Error&) {
    }
  }
  // What was accepted must be written and read back unchanged.
  const SafeTensorsFile again = parse_safetensors(serialize_safetensors(file), "roundtrip");
  if (again.metadata != file.metadata || again.tensors.size() != file.tensors.size()) fuzz::fail("round trip: keys differ");
  for (const auto& [name, t] : file.tensors) {
    const StoredTensor& u = again.at(name);
    if (u.dtype != t.dtype || u.shape != t.shape || u.bytes != t.bytes) fuzz::fail("round trip differs for", name);
  }
  return 0;
}
