// Module registration, recursive naming, train/eval and strict state-dict loading.
#include "nn/module.h"

#include <algorithm>

#include "common/check.h"

namespace grasp::nn {

std::mt19937_64& generator() {
  static std::mt19937_64 gen(0x9e3779b97f4a7c15ULL);
  return gen;
}
void manual_seed(uint64_t seed) { generator().seed(seed); }

std::string LoadReport::summary() const {
  std::string s;
  auto add = [&s](const char* what, const std::vector<std::string>& v) {
    if (v.empty()) return;
    s += (s.empty() ? "" : "; ") + std::string(what) + " (" + std::to_string(v.size()) + "): ";
    for (size_t i = 0; i < v.size() && i < 10; ++i) s += (i ? ", " : "") + v[i];
    if (v.size() > 10) s += ", ...";
  };
  add("missing keys", missing);
  add("unexpected keys", unexpected);
  add("shape mismatches", mismatched);
  return s.empty() ? "all keys matched" : s;
}

void Module::train(bool on) {
  training_ = on;
  for (auto& [name, child] : children_) child->train(on);
}

Tensor Module::register_parameter(const std::string& name, Tensor value) {
  value.set_requires_grad(true);
  params_.emplace_back(name, value);
  return value;
}

Tensor Module::register_buffer(const std::string& name, Tensor value, bool integer) {
  buffers_.emplace_back(name, value);
  if (integer) integer_buffers_.push_back(name);
  return value;
}

void Module::collect(const std::string& prefix, NamedTensors* params, NamedTensors* buffers, bool interleave) const {
  for (const auto& [n, t] : params_)
    if (params) params->emplace_back(prefix + n, t);
  for (const auto& [n, t] : buffers_)
    if (buffers) buffers->emplace_back(prefix + n, t);
  for (const auto& [n, child] : children_) child->collect(prefix + n + ".", params, interleave ? params : buffers, interleave);
}

NamedTensors Module::named_parameters() const {
  NamedTensors out;
  collect("", &out, nullptr, false);
  return out;
}

std::vector<Tensor> Module::parameters() const {
  std::vector<Tensor> out;
  for (auto& [n, t] : named_parameters()) out.push_back(t);
  return out;
}

NamedTensors Module::named_buffers() const {
  NamedTensors out;
  collect("", nullptr, &out, false);
  return out;
}

NamedTensors Module::state_dict() const {
  NamedTensors out;
  collect("", &out, &out, true);
  return out;
}

bool Module::is_integer_buffer(const std::string& dotted) const {
  const auto dot = dotted.find('.');
  if (dot == std::string::npos)
    return std::find(integer_buffers_.begin(), integer_buffers_.end(), dotted) != integer_buffers_.end();
  const std::string head = dotted.substr(0, dot);
  for (const auto& [n, child] : children_)
    if (n == head) return child->is_integer_buffer(dotted.substr(dot + 1));
  return false;
}

int64_t Module::num_parameters() const {
  int64_t n = 0;
  for (const auto& [name, t] : named_parameters()) n += t.numel();
  return n;
}

void Module::apply(const std::function<void(Module&)>& fn) {
  fn(*this);
  for (auto& [n, child] : children_) child->apply(fn);
}

void Module::zero_grad() {
  for (auto& [n, t] : named_parameters()) t.zero_grad();
}

LoadReport Module::load_state_dict(const std::map<std::string, Tensor>& state, bool strict) {
  LoadReport report;
  const NamedTensors mine = state_dict();
  std::map<std::string, Tensor> by_name(mine.begin(), mine.end());
  for (const auto& [name, t] : mine) {
    auto it = state.find(name);
    if (it == state.end()) report.missing.push_back(name);
    else if (it->second.shape() != t.shape())
      report.mismatched.push_back(name + ": file " + ag::shape_str(it->second.shape()) + ", model " + ag::shape_str(t.shape()));
  }
  for (const auto& [name, t] : state)
    if (!by_name.count(name)) report.unexpected.push_back(name);
  GRASP_CHECK(!strict || report.ok(), "load_state_dict (", type_name_, "): ", report.summary());
  ag::NoGradGuard guard;
  for (const auto& [name, t] : mine) {
    auto it = state.find(name);
    if (it != state.end() && it->second.shape() == t.shape()) {
      Tensor dst = t;
      dst.copy_(it->second);
    }
  }
  return report;
}

}  // namespace grasp::nn
