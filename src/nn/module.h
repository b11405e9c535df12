// Module: named parameters, buffers and children; train/eval; PyTorch-style dotted state dicts.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "autograd/autograd.h"

namespace grasp::nn {

using ag::Shape;
using ag::Tensor;
using NamedTensors = std::vector<std::pair<std::string, Tensor>>;

// The process-wide generator used for initialisation and dropout masks (seed it for
// reproducible runs; its state is saved in checkpoints).
std::mt19937_64& generator();
void manual_seed(uint64_t seed);

// Result of load_state_dict: what did not match, by name.
struct LoadReport {
  std::vector<std::string> missing;     // expected by the model, absent from the file
  std::vector<std::string> unexpected;  // in the file, unknown to the model
  std::vector<std::string> mismatched;  // "name: file [a, b], model [c, d]"
  bool ok() const { return missing.empty() && unexpected.empty() && mismatched.empty(); }
  std::string summary() const;
};

class Module {
 public:
  virtual ~Module() = default;
  explicit Module(std::string type_name) : type_name_(std::move(type_name)) {}

  // Behaviour mode only (dropout, batch-norm statistics); independent of grad mode.
  void train(bool on = true);
  void eval() { train(false); }
  bool is_training() const { return training_; }

  NamedTensors named_parameters() const;  // recursive, dotted names, registration order
  std::vector<Tensor> parameters() const;
  NamedTensors named_buffers() const;
  NamedTensors state_dict() const;  // parameters and buffers, as PyTorch orders them per module
  bool is_integer_buffer(const std::string& dotted_name) const;  // e.g. num_batches_tracked (I64 on disk)
  int64_t num_parameters() const;
  void zero_grad();
  void apply(const std::function<void(Module&)>& fn);  // fn on this module and all descendants

  // Copies values in place (handles held by optimizers stay valid). strict: any missing,
  // unexpected or mismatched key throws with all of them named; otherwise matching keys load.
  LoadReport load_state_dict(const std::map<std::string, Tensor>& state, bool strict = true);

  const std::string& type_name() const { return type_name_; }
  const std::vector<std::pair<std::string, std::shared_ptr<Module>>>& children() const { return children_; }

 protected:
  Tensor register_parameter(const std::string& name, Tensor value);
  Tensor register_buffer(const std::string& name, Tensor value, bool integer = false);
  template <typename M>
  std::shared_ptr<M> register_module(const std::string& name, std::shared_ptr<M> child) {
    children_.emplace_back(name, child);
    child->local_name_ = name;
    return child;
  }

 public:
  const std::string& local_name() const { return local_name_; }  // name given by the parent

 protected:

 private:
  void collect(const std::string& prefix, NamedTensors* params, NamedTensors* buffers, bool interleave) const;

  std::string type_name_;
  std::string local_name_;
  bool training_ = true;
  NamedTensors params_;
  NamedTensors buffers_;
  std::vector<std::string> integer_buffers_;
  std::vector<std::pair<std::string, std::shared_ptr<Module>>> children_;
};

}  // namespace grasp::nn
