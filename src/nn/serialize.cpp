// Module <-> safetensors conversion.
#include "nn/serialize.h"

#include <cmath>

#include "common/check.h"

namespace grasp::nn {

ag::Tensor to_tensor(const StoredTensor& stored) {
  return ag::Tensor::from_vector(ag::Shape(stored.shape.begin(), stored.shape.end()), stored.to_f32());
}

StoredTensor to_stored(const ag::Tensor& t, bool as_int64) {
  const std::vector<int64_t> shape(t.shape().begin(), t.shape().end());
  if (!as_int64) return StoredTensor::from_f32(shape, t.data());
  std::vector<int64_t> v(static_cast<size_t>(t.numel()));
  for (int64_t i = 0; i < t.numel(); ++i) v[i] = static_cast<int64_t>(std::llround(t.data()[i]));
  return StoredTensor::from_i64(shape, v.data());
}

std::map<std::string, ag::Tensor> vqvae_state(const SafeTensorsFile& file) {
  bool prefixed = false;
  for (const auto& [name, t] : file.tensors) prefixed = prefixed || name.rfind("vqvae.", 0) == 0;
  std::map<std::string, ag::Tensor> state;
  for (auto& [name, t] : tensors_with_prefix(file, prefixed ? "vqvae." : ""))
    if (name.rfind("optim.", 0) != 0) state.emplace(name, t);
  return state;
}

std::map<std::string, ag::Tensor> tensors_with_prefix(const SafeTensorsFile& file, const std::string& prefix) {
  std::map<std::string, ag::Tensor> out;
  for (const auto& [name, t] : file.tensors)
    if (name.rfind(prefix, 0) == 0) out.emplace(name.substr(prefix.size()), to_tensor(t));
  return out;
}

LoadReport load_weights(Module& model, const std::filesystem::path& path, bool strict) {
  const SafeTensorsFile file = read_safetensors(path);
  std::map<std::string, ag::Tensor> state;
  for (const auto& [name, t] : file.tensors)
    if (name.rfind("optim.", 0) != 0) state.emplace(name, to_tensor(t));
  try {
    return model.load_state_dict(state, strict);
  } catch (const Error& e) {
    GRASP_FAIL(path.string(), ": ", e.what());
  }
}

std::map<std::string, StoredTensor> stored_state(const Module& model, const std::string& prefix) {
  std::map<std::string, StoredTensor> out;
  for (const auto& [name, t] : model.state_dict()) out.emplace(prefix + name, to_stored(t, model.is_integer_buffer(name)));
  return out;
}

}  // namespace grasp::nn
