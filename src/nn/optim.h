// Optimizers with PyTorch semantics (Adam, SGD with momentum); per-parameter state keyed by name.
#pragma once
#include <map>
#include <string>

#include "common/safetensors.h"
#include "nn/module.h"

namespace grasp::nn {

struct AdamOptions {
  float lr = 1e-3f;
  float beta1 = 0.9f;
  float beta2 = 0.999f;
  float eps = 1e-8f;
  float weight_decay = 0.f;  // L2 added to the gradient, as torch.optim.Adam
};

struct SgdOptions {
  float lr = 1e-2f;
  float momentum = 0.9f;
  float weight_decay = 0.f;
};

class Optimizer {
 public:
  explicit Optimizer(NamedTensors params) : params_(std::move(params)) {}
  virtual ~Optimizer() = default;
  virtual void step() = 0;  // parameters without a gradient are skipped
  void zero_grad();
  virtual float lr() const = 0;
  virtual void set_lr(float lr) = 0;
  int64_t steps() const { return step_; }
  // State as named tensors under `prefix` ("optim."), and back (strict: names must match).
  virtual std::map<std::string, StoredTensor> state_dict(const std::string& prefix = "optim.") const = 0;
  virtual void load_state_dict(const SafeTensorsFile& file, const std::string& prefix = "optim.") = 0;

 protected:
  NamedTensors params_;
  int64_t step_ = 0;
};

class Adam : public Optimizer {
 public:
  Adam(NamedTensors params, AdamOptions options);  // validates every option, naming the field
  void step() override;
  float lr() const override { return options_.lr; }
  void set_lr(float lr) override { options_.lr = lr; }
  std::map<std::string, StoredTensor> state_dict(const std::string& prefix) const override;
  void load_state_dict(const SafeTensorsFile& file, const std::string& prefix) override;

 private:
  AdamOptions options_;
  std::map<std::string, ag::Tensor> exp_avg_, exp_avg_sq_;
};

class Sgd : public Optimizer {
 public:
  Sgd(NamedTensors params, SgdOptions options);
  void step() override;
  float lr() const override { return options_.lr; }
  void set_lr(float lr) override { options_.lr = lr; }
  std::map<std::string, StoredTensor> state_dict(const std::string& prefix) const override;
  void load_state_dict(const SafeTensorsFile& file, const std::string& prefix) override;

 private:
  SgdOptions options_;
  std::map<std::string, ag::Tensor> momentum_buffer_;
};

}  // namespace grasp::nn
