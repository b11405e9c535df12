// Tensor: a cheap shared handle to contiguous row-major float32 storage plus its autograd state.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "autograd/storage.h"

namespace grasp::ag {

using Shape = std::vector<int64_t>;

int64_t numel_of(const Shape& shape);
std::string shape_str(const Shape& shape);

struct Node;
struct TensorImpl;

// Shared handle: copying a Tensor copies the pointer, never the data. A default-constructed
// Tensor is "undefined" (defined() == false), used e.g. for an absent bias or gradient.
class Tensor {
 public:
  Tensor() = default;
  explicit Tensor(std::shared_ptr<TensorImpl> impl) : impl_(std::move(impl)) {}

  // Factories. All return leaf tensors with requires_grad = false.
  static Tensor empty(const Shape& shape);  // uninitialised values
  static Tensor zeros(const Shape& shape);
  static Tensor ones(const Shape& shape);
  static Tensor full(const Shape& shape, float value);
  static Tensor scalar(float value);  // shape []
  static Tensor from_vector(const Shape& shape, std::vector<float> values);
  static Tensor randn(const Shape& shape, std::mt19937_64& gen, float mean = 0.f, float std = 1.f);
  static Tensor uniform(const Shape& shape, std::mt19937_64& gen, float low, float high);

  bool defined() const { return impl_ != nullptr; }
  const Shape& shape() const;
  int64_t dim() const { return static_cast<int64_t>(shape().size()); }
  int64_t size(int64_t axis) const;  // negative axes count from the end
  int64_t numel() const;
  float* data();
  const float* data() const;
  std::vector<float> to_vector() const;
  float item() const;  // the value of a one-element tensor
  float at(const std::vector<int64_t>& index) const;

  // Autograd state.
  bool requires_grad() const;
  Tensor& set_requires_grad(bool value);  // only on leaves
  bool is_leaf() const;
  const std::shared_ptr<Node>& grad_fn() const;
  Tensor grad() const;  // undefined until a backward pass reaches this leaf
  void set_grad(Tensor g);
  void zero_grad();  // drops the gradient

  // Reverse-mode pass from this tensor. `grad_output` defaults to ones for a one-element tensor.
  // The graph is freed afterwards unless retain_graph is true.
  void backward(Tensor grad_output = {}, bool retain_graph = false) const;

  Tensor detach() const;  // shares storage, no history
  Tensor clone() const;   // deep copy of the values, no history
  void copy_(const Tensor& src);  // overwrite values in place (shapes must match), no history
  void fill_(float value);

  // Shares the storage with a new shape (same numel); differentiable.
  Tensor reshape(const Shape& shape) const;

  TensorImpl* impl() const { return impl_.get(); }
  const std::shared_ptr<TensorImpl>& impl_ptr() const { return impl_; }
  std::string to_string(int64_t max_values = 8) const;

 private:
  std::shared_ptr<TensorImpl> impl_;
};

struct TensorImpl {
  Shape shape;
  std::shared_ptr<Storage> storage;  // numel(shape) floats; shared by reshape views and detach()
  bool requires_grad = false;
  Tensor grad;
  std::shared_ptr<Node> grad_fn;            // the op that produced it (null for leaves)
  std::weak_ptr<Node> grad_accumulator;     // for leaves that require grad
};

std::ostream& operator<<(std::ostream& os, const Tensor& t);

}  // namespace grasp::ag
