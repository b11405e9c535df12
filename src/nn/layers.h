// Layers: Conv2d, ConvTranspose2d, BatchNorm2d, Dropout, MaxPool2d, activations, Sequential.
#pragma once
#include <functional>

#include "nn/module.h"

namespace grasp::nn {

// A module with a single-tensor forward.
class Layer : public Module {
 public:
  using Module::Module;
  virtual Tensor forward(const Tensor& x) = 0;  // x [N, C, H, W] unless stated
  // forward() plus an entry in the active LayerTrace (if any), named by the registration path.
  Tensor operator()(const Tensor& x);
  // One line describing the layer ("Conv2d(4, 32, k=9, s=1, p=4)").
  virtual std::string describe() const { return type_name(); }
};

// Records every layer call made through Layer::operator() in this thread while alive
// (used by `grasp info` for the per-layer table of output shapes and parameters).
struct TraceEntry {
  std::string path;      // dotted registration path, e.g. "inception1.conv_cat2"
  std::string describe;  // Layer::describe()
  Shape output_shape;
  int64_t parameters;    // parameters of this layer (recursive)
  int depth;             // nesting depth, 0 = top level
};
class LayerTrace {
 public:
  LayerTrace();
  ~LayerTrace();
  std::vector<TraceEntry> entries;
};

struct Conv2dConfig {
  int in = 1, out = 1, kernel = 1, stride = 1, padding = 0;
  bool bias = true;
};

class Conv2d : public Layer {
 public:
  explicit Conv2d(Conv2dConfig c);  // PyTorch default init
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  const Conv2dConfig config;
  Tensor weight;  // [out, in, k, k]
  Tensor bias;    // [out] or undefined
};

struct ConvTranspose2dConfig {
  int in = 1, out = 1, kernel = 1, stride = 1, padding = 0, output_padding = 0;
  bool bias = true;
};

class ConvTranspose2d : public Layer {
 public:
  explicit ConvTranspose2d(ConvTranspose2dConfig c);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  const ConvTranspose2dConfig config;
  Tensor weight;  // [in, out, k, k] (PyTorch layout)
  Tensor bias;    // [out] or undefined
};

class BatchNorm2d : public Layer {
 public:
  explicit BatchNorm2d(int channels, float momentum = 0.1f, float eps = 1e-5f);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  const int channels;
  const float momentum, eps;
  Tensor weight, bias;               // [C]
  Tensor running_mean, running_var;  // [C] buffers
  Tensor num_batches_tracked;        // [] integer buffer
  bool relu = false;                 // forward returns max(0, BN(x)) in one op (ag::BatchNormOptions::relu)
};

class Dropout : public Layer {
 public:
  explicit Dropout(float p);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  float p;
};

class MaxPool2d : public Layer {
 public:
  MaxPool2d(int kernel, int stride, int padding);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  const int kernel, stride, padding;
};

// Stateless activation (ReLU, Sigmoid, Tanh).
class Activation : public Layer {
 public:
  Activation(std::string name, std::function<Tensor(const Tensor&)> f) : Layer(std::move(name)), f_(std::move(f)) {}
  Tensor forward(const Tensor& x) override { return f_(x); }

 private:
  std::function<Tensor(const Tensor&)> f_;
};
std::shared_ptr<Layer> ReLU();
std::shared_ptr<Layer> Sigmoid();
std::shared_ptr<Layer> Tanh();

// Children named "0", "1", ... as torch.nn.Sequential.
class Sequential : public Layer {
 public:
  Sequential() : Layer("Sequential") {}
  Sequential& add(std::shared_ptr<Layer> layer);
  Tensor forward(const Tensor& x) override;
  const std::vector<std::shared_ptr<Layer>>& layers() const { return layers_; }

 private:
  std::vector<std::shared_ptr<Layer>> layers_;
};

}  // namespace grasp::nn
