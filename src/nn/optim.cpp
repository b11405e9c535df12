// Adam and SGD updates (PyTorch formulas) and their serialisable state.
#include "nn/optim.h"

#include <cmath>

#include "common/check.h"
#include "nn/serialize.h"

namespace grasp::nn {

void Optimizer::zero_grad() {
  for (auto& [n, p] : params_) p.zero_grad();
}

namespace {
void check_option(bool ok, const char* optimizer, const char* field, float value, const char* expected) {
  GRASP_CHECK(ok, optimizer, ": option '", field, "' = ", value, " is invalid (expected ", expected, ")");
}

ag::Tensor load_state_tensor(const SafeTensorsFile& file, const std::string& key, const ag::Tensor& like) {
  ag::Tensor t = to_tensor(file.at(key));
  GRASP_CHECK(t.shape() == like.shape(), file.source, ": optimizer state '", key, "' has shape ", t.shape(),
              ", the parameter has ", like.shape());
  return t;
}

int64_t load_step(const SafeTensorsFile& file, const std::string& prefix) {
  return static_cast<int64_t>(std::llround(file.at(prefix + "step").to_f64().at(0)));
}

StoredTensor step_tensor(int64_t step) { return StoredTensor::from_i64({}, &step); }
}  // namespace

Adam::Adam(NamedTensors params, AdamOptions o) : Optimizer(std::move(params)), options_(o) {
  check_option(o.lr >= 0.f && std::isfinite(o.lr), "Adam", "lr", o.lr, ">= 0");
  check_option(o.beta1 >= 0.f && o.beta1 < 1.f, "Adam", "beta1", o.beta1, "in [0, 1)");
  check_option(o.beta2 >= 0.f && o.beta2 < 1.f, "Adam", "beta2", o.beta2, "in [0, 1)");
  check_option(o.eps > 0.f, "Adam", "eps", o.eps, "> 0");
  check_option(o.weight_decay >= 0.f, "Adam", "weight_decay", o.weight_decay, ">= 0");
}

void Adam::step() {
  ag::NoGradGuard guard;
  ++step_;
  const double bc1 = 1.0 - std::pow(static_cast<double>(options_.beta1), static_cast<double>(step_));
  const double bc2 = 1.0 - std::pow(static_cast<double>(options_.beta2), static_cast<double>(step_));
  const float step_size = static_cast<float>(options_.lr / bc1);
  const float sqrt_bc2 = static_cast<float>(std::sqrt(bc2));
  const float b1 = options_.beta1, b2 = options_.beta2, eps = options_.eps, wd = options_.weight_decay;
  for (auto& [name, p] : params_) {
    ag::Tensor g = p.grad();
    if (!g.defined()) continue;
    auto [m_it, m_new] = exp_avg_.try_emplace(name, ag::Tensor());
    if (!m_it->second.defined()) m_it->second = ag::Tensor::zeros(p.shape());
    auto [v_it, v_new] = exp_avg_sq_.try_emplace(name, ag::Tensor());
    if (!v_it->second.defined()) v_it->second = ag::Tensor::zeros(p.shape());
    float* pp = p.data();
    const float* pg = g.data();
    float* pm = m_it->second.data();
    float* pv = v_it->second.data();
    const int64_t n = p.numel();
#pragma omp parallel for if (n > (1 << 16)) schedule(static)
    for (int64_t i = 0; i < n; ++i) {
      const float gi = wd != 0.f ? pg[i] + wd * pp[i] : pg[i];
      pm[i] = b1 * pm[i] + (1.f - b1) * gi;
      pv[i] = b2 * pv[i] + (1.f - b2) * gi * gi;
      const float denom = std::sqrt(pv[i]) / sqrt_bc2 + eps;
      pp[i] -= step_size * pm[i] / denom;
    }
  }
}

std::map<std::string, StoredTensor> Adam::state_dict(const std::string& prefix) const {
  std::map<std::string, StoredTensor> out;
  out[prefix + "step"] = step_tensor(step_);
  for (const auto& [name, m] : exp_avg_) out[prefix + name + ".exp_avg"] = to_stored(m);
  for (const auto& [name, v] : exp_avg_sq_) out[prefix + name + ".exp_avg_sq"] = to_stored(v);
  return out;
}

void Adam::load_state_dict(const SafeTensorsFile& file, const std::string& prefix) {
  step_ = load_step(file, prefix);
  exp_avg_.clear();
  exp_avg_sq_.clear();
  for (const auto& [name, p] : params_) {
    const std::string m = prefix + name + ".exp_avg", v = prefix + name + ".exp_avg_sq";
    if (!file.contains(m)) continue;  // the parameter had no gradient yet
    exp_avg_[name] = load_state_tensor(file, m, p);
    exp_avg_sq_[name] = load_state_tensor(file, v, p);
  }
}

Sgd::Sgd(NamedTensors params, SgdOptions o) : Optimizer(std::move(params)), options_(o) {
  check_option(o.lr >= 0.f && std::isfinite(o.lr), "SGD", "lr", o.lr, ">= 0");
  check_option(o.momentum >= 0.f && o.momentum < 1.f, "SGD", "momentum", o.momentum, "in [0, 1)");
  check_option(o.weight_decay >= 0.f, "SGD", "weight_decay", o.weight_decay, ">= 0");
}

void Sgd::step() {
  ag::NoGradGuard guard;
  ++step_;
  for (auto& [name, p] : params_) {
    ag::Tensor g = p.grad();
    if (!g.defined()) continue;
    float* pp = p.data();
    const float* pg = g.data();
    const int64_t n = p.numel();
    const float wd = options_.weight_decay, mom = options_.momentum, lr = options_.lr;
    if (mom == 0.f) {
      for (int64_t i = 0; i < n; ++i) pp[i] -= lr * (pg[i] + wd * pp[i]);
      continue;
    }
    auto it = momentum_buffer_.find(name);
    const bool first = it == momentum_buffer_.end();
    if (first) it = momentum_buffer_.emplace(name, ag::Tensor::zeros(p.shape())).first;
    float* pb = it->second.data();
    for (int64_t i = 0; i < n; ++i) {
      const float gi = pg[i] + wd * pp[i];
      pb[i] = first ? gi : mom * pb[i] + gi;
      pp[i] -= lr * pb[i];
    }
  }
}

std::map<std::string, StoredTensor> Sgd::state_dict(const std::string& prefix) const {
  std::map<std::string, StoredTensor> out;
  out[prefix + "step"] = step_tensor(step_);
  for (const auto& [name, b] : momentum_buffer_) out[prefix + name + ".momentum_buffer"] = to_stored(b);
  return out;
}

void Sgd::load_state_dict(const SafeTensorsFile& file, const std::string& prefix) {
  step_ = load_step(file, prefix);
  momentum_buffer_.clear();
  for (const auto& [name, p] : params_) {
    const std::string key = prefix + name + ".momentum_buffer";
    if (file.contains(key)) momentum_buffer_[name] = load_state_tensor(file, key, p);
  }
}

}  // namespace grasp::nn
