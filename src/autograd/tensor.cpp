// Tensor handle: factories, accessors, detach/clone and the leaf gradient API.
#include "autograd/tensor.h"

#include <algorithm>
#include <cstring>
#include <ostream>
#include <sstream>

#include "autograd/grad_mode.h"
#include "autograd/node.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

int64_t numel_of(const Shape& shape) {
  int64_t n = 1;
  for (int64_t d : shape) n *= d;
  return n;
}

std::string shape_str(const Shape& shape) { return str_cat(shape); }

static std::shared_ptr<TensorImpl> make_impl(const Shape& shape) {
  for (int64_t d : shape) GRASP_CHECK(d >= 0, "tensor: negative dimension in shape ", shape);
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape;
  impl->storage = std::make_shared<Storage>(static_cast<size_t>(numel_of(shape)));
  return impl;
}

Tensor Tensor::empty(const Shape& shape) { return Tensor(make_impl(shape)); }
Tensor Tensor::zeros(const Shape& shape) { return full(shape, 0.f); }
Tensor Tensor::ones(const Shape& shape) { return full(shape, 1.f); }
Tensor Tensor::full(const Shape& shape, float value) {
  Tensor t = empty(shape);
  t.fill_(value);
  return t;
}
Tensor Tensor::scalar(float value) { return full({}, value); }

Tensor Tensor::from_vector(const Shape& shape, std::vector<float> values) {
  GRASP_CHECK(static_cast<int64_t>(values.size()) == numel_of(shape), "from_vector: shape ", shape, " needs ",
              numel_of(shape), " values, got ", values.size());
  Tensor t = empty(shape);
  std::copy(values.begin(), values.end(), t.data());
  return t;
}

Tensor Tensor::randn(const Shape& shape, std::mt19937_64& gen, float mean, float std) {
  Tensor t = empty(shape);
  std::normal_distribution<float> dist(mean, std);
  for (float *p = t.data(), *end = p + t.numel(); p != end; ++p) *p = dist(gen);
  return t;
}

Tensor Tensor::uniform(const Shape& shape, std::mt19937_64& gen, float low, float high) {
  Tensor t = empty(shape);
  std::uniform_real_distribution<float> dist(low, high);
  for (float *p = t.data(), *end = p + t.numel(); p != end; ++p) *p = dist(gen);
  return t;
}

const Shape& Tensor::shape() const {
  GRASP_CHECK(impl_, "tensor: use of an undefined tensor");
  return impl_->shape;
}

int64_t Tensor::size(int64_t axis) const {
  const int64_t d = dim();
  const int64_t a = axis < 0 ? axis + d : axis;
  GRASP_CHECK(a >= 0 && a < d, "size: axis ", axis, " out of range for shape ", shape());
  return shape()[a];
}

int64_t Tensor::numel() const { return numel_of(shape()); }
float* Tensor::data() {
  GRASP_CHECK(impl_, "tensor: use of an undefined tensor");
  return impl_->storage->data();
}
const float* Tensor::data() const {
  GRASP_CHECK(impl_, "tensor: use of an undefined tensor");
  return impl_->storage->data();
}
std::vector<float> Tensor::to_vector() const { return std::vector<float>(data(), data() + numel()); }

float Tensor::item() const {
  GRASP_CHECK(numel() == 1, "item: expected a one-element tensor, got shape ", shape());
  return data()[0];
}

float Tensor::at(const std::vector<int64_t>& index) const {
  GRASP_CHECK(static_cast<int64_t>(index.size()) == dim(), "at: index ", index, " does not match shape ", shape());
  int64_t off = 0;
  for (size_t i = 0; i < index.size(); ++i) {
    GRASP_CHECK(index[i] >= 0 && index[i] < shape()[i], "at: index ", index, " out of range for shape ", shape());
    off = off * shape()[i] + index[i];
  }
  return data()[off];
}

bool Tensor::requires_grad() const { return impl_ && impl_->requires_grad; }

Tensor& Tensor::set_requires_grad(bool value) {
  GRASP_CHECK(is_leaf(), "set_requires_grad: only leaf tensors can change requires_grad (use detach())");
  impl_->requires_grad = value;
  return *this;
}

bool Tensor::is_leaf() const { return impl_ && impl_->grad_fn == nullptr; }

const std::shared_ptr<Node>& Tensor::grad_fn() const {
  static const std::shared_ptr<Node> none;
  return impl_ ? impl_->grad_fn : none;
}

Tensor Tensor::grad() const { return impl_ ? impl_->grad : Tensor(); }
void Tensor::set_grad(Tensor g) {
  GRASP_CHECK(!g.defined() || g.shape() == shape(), "set_grad: gradient shape ", g.shape(),
              " does not match tensor shape ", shape());
  impl_->grad = std::move(g);
}
void Tensor::zero_grad() {
  if (impl_) impl_->grad = Tensor();
}

Tensor Tensor::detach() const {
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = shape();
  impl->storage = impl_->storage;
  Tensor out(impl);
  if (tracing()) note_op("detach", out, {*this});
  return out;
}

Tensor Tensor::clone() const {
  Tensor t = empty(shape());
  std::copy(data(), data() + numel(), t.data());
  if (tracing()) note_op("clone", t, {*this});
  return t;
}

void Tensor::copy_(const Tensor& src) {
  GRASP_CHECK(src.shape() == shape(), "copy_: source shape ", src.shape(), " does not match ", shape());
  std::memcpy(data(), src.data(), sizeof(float) * static_cast<size_t>(numel()));
}

void Tensor::fill_(float value) { std::fill(data(), data() + numel(), value); }

Tensor Tensor::reshape(const Shape& new_shape) const {
  Shape s = new_shape;
  int64_t infer = -1, known = 1;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s[i] == -1) {
      GRASP_CHECK(infer < 0, "reshape: more than one -1 in ", new_shape);
      infer = static_cast<int64_t>(i);
    } else {
      known *= s[i];
    }
  }
  if (infer >= 0) {
    GRASP_CHECK(known > 0 && numel() % known == 0, "reshape: cannot reshape ", shape(), " to ", new_shape);
    s[infer] = numel() / known;
  }
  GRASP_CHECK(numel_of(s) == numel(), "reshape: cannot reshape ", shape(), " (", numel(), " values) to ", new_shape);
  auto impl = std::make_shared<TensorImpl>();
  impl->shape = s;
  impl->storage = impl_->storage;
  Tensor out(impl);
  if (tracing()) note_op("reshape", out, {*this}, {{"shape", s}});
  const Shape in_shape = shape();
  return record("reshape", out, {*this}, {}, [in_shape](Node&, const Tensor& g) -> std::vector<Tensor> {
    return {g.detach().reshape(in_shape)};
  });
}

std::string Tensor::to_string(int64_t max_values) const {
  if (!impl_) return "Tensor(undefined)";
  std::ostringstream os;
  os << "Tensor(shape=" << shape_str(shape()) << ", values=[";
  const int64_t n = std::min(numel(), max_values);
  for (int64_t i = 0; i < n; ++i) os << (i ? ", " : "") << data()[i];
  if (numel() > n) os << ", ...";
  os << "]" << (requires_grad() ? ", requires_grad" : "") << ")";
  return os.str();
}

std::ostream& operator<<(std::ostream& os, const Tensor& t) { return os << t.to_string(); }

}  // namespace grasp::ag
