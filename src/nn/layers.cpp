// Layer implementations on the autograd ops.
#include "nn/layers.h"

#include "common/check.h"
#include "nn/init.h"

namespace grasp::nn {

namespace {
thread_local LayerTrace* active_trace = nullptr;
thread_local std::vector<std::string> call_path;
}  // namespace

LayerTrace::LayerTrace() { active_trace = this; }
LayerTrace::~LayerTrace() { active_trace = nullptr; }

Tensor Layer::operator()(const Tensor& x) {
  if (!active_trace) return forward(x);
  call_path.push_back(local_name().empty() ? type_name() : local_name());
  Tensor y = forward(x);
  std::string path;
  for (const auto& p : call_path) path += (path.empty() ? "" : ".") + p;
  active_trace->entries.push_back({path, describe(), y.shape(), num_parameters(), static_cast<int>(call_path.size()) - 1});
  call_path.pop_back();
  return y;
}

Conv2d::Conv2d(Conv2dConfig c) : Layer("Conv2d"), config(c) {
  GRASP_CHECK(c.in > 0 && c.out > 0 && c.kernel > 0 && c.stride > 0 && c.padding >= 0,
              "Conv2d: invalid configuration in=", c.in, " out=", c.out, " kernel=", c.kernel, " stride=", c.stride,
              " padding=", c.padding);
  weight = register_parameter("weight", Tensor::empty({c.out, c.in, c.kernel, c.kernel}));
  if (c.bias) bias = register_parameter("bias", Tensor::empty({c.out}));
  init::pytorch_default(weight, bias, init::FanLayout::Conv);
}

Tensor Conv2d::forward(const Tensor& x) { return ag::conv2d(x, weight, bias, {config.stride, config.padding}); }

std::string Conv2d::describe() const {
  return str_cat("Conv2d(", config.in, ", ", config.out, ", k=", config.kernel, ", s=", config.stride, ", p=",
                 config.padding, config.bias ? "" : ", bias=false", ")");
}

ConvTranspose2d::ConvTranspose2d(ConvTranspose2dConfig c) : Layer("ConvTranspose2d"), config(c) {
  GRASP_CHECK(c.in > 0 && c.out > 0 && c.kernel > 0 && c.stride > 0 && c.padding >= 0 && c.output_padding >= 0 &&
                  c.output_padding < c.stride,
              "ConvTranspose2d: invalid configuration in=", c.in, " out=", c.out, " kernel=", c.kernel,
              " stride=", c.stride, " padding=", c.padding, " output_padding=", c.output_padding);
  weight = register_parameter("weight", Tensor::empty({c.in, c.out, c.kernel, c.kernel}));
  if (c.bias) bias = register_parameter("bias", Tensor::empty({c.out}));
  init::pytorch_default(weight, bias, init::FanLayout::ConvTranspose);
}

Tensor ConvTranspose2d::forward(const Tensor& x) {
  return ag::conv_transpose2d(x, weight, bias, {config.stride, config.padding, config.output_padding});
}

std::string ConvTranspose2d::describe() const {
  return str_cat("ConvTranspose2d(", config.in, ", ", config.out, ", k=", config.kernel, ", s=", config.stride,
                 ", p=", config.padding, ", op=", config.output_padding, ")");
}

BatchNorm2d::BatchNorm2d(int c, float m, float e) : Layer("BatchNorm2d"), channels(c), momentum(m), eps(e) {
  GRASP_CHECK(c > 0, "BatchNorm2d: channels must be positive, got ", c);
  weight = register_parameter("weight", Tensor::ones({c}));
  bias = register_parameter("bias", Tensor::zeros({c}));
  running_mean = register_buffer("running_mean", Tensor::zeros({c}));
  running_var = register_buffer("running_var", Tensor::ones({c}));
  num_batches_tracked = register_buffer("num_batches_tracked", Tensor::zeros({}), /*integer=*/true);
}

Tensor BatchNorm2d::forward(const Tensor& x) {
  if (is_training()) num_batches_tracked.data()[0] += 1.f;
  return ag::batch_norm2d(x, weight, bias, running_mean, running_var, {is_training(), momentum, eps, relu});
}

std::string BatchNorm2d::describe() const { return str_cat("BatchNorm2d(", channels, ")", relu ? " + ReLU" : ""); }

Dropout::Dropout(float prob) : Layer("Dropout"), p(prob) {
  GRASP_CHECK(p >= 0.f && p < 1.f, "Dropout: probability must be in [0, 1), got ", p);
}

Tensor Dropout::forward(const Tensor& x) { return ag::dropout(x, p, is_training(), generator()); }
std::string Dropout::describe() const { return str_cat("Dropout(p=", p, ")"); }

MaxPool2d::MaxPool2d(int k, int s, int pad) : Layer("MaxPool2d"), kernel(k), stride(s), padding(pad) {}
Tensor MaxPool2d::forward(const Tensor& x) { return ag::max_pool2d(x, kernel, stride, padding); }
std::string MaxPool2d::describe() const { return str_cat("MaxPool2d(k=", kernel, ", s=", stride, ", p=", padding, ")"); }

std::shared_ptr<Layer> ReLU() { return std::make_shared<Activation>("ReLU", [](const Tensor& x) { return ag::relu(x); }); }
std::shared_ptr<Layer> Sigmoid() {
  return std::make_shared<Activation>("Sigmoid", [](const Tensor& x) { return ag::sigmoid(x); });
}
std::shared_ptr<Layer> Tanh() { return std::make_shared<Activation>("Tanh", [](const Tensor& x) { return ag::tanh(x); }); }

Sequential& Sequential::add(std::shared_ptr<Layer> layer) {
  register_module(std::to_string(layers_.size()), layer);
  layers_.push_back(std::move(layer));
  return *this;
}

Tensor Sequential::forward(const Tensor& x) {
  Tensor y = x;
  for (auto& l : layers_) y = (*l)(y);
  return y;
}

}  // namespace grasp::nn
