// The generative grasp network interface and the shared encoder/decoder of GI-NNet and GR-ConvNet.
#pragma once
#include <string>

#include "nn/layers.h"
#include "nn/models/vqvae_config.h"

namespace grasp::nn {

// Per-pixel outputs, each [N, 1, H, W]: quality, cos 2θ, sin 2θ, width (/ output_size/2 scale).
struct GraspOutput {
  Tensor pos, cos, sin, width;
};

struct ModelConfig {
  std::string arch = "ginnet";  // ginnet | grconvnet | ggcnn | rginnet | vqvae (not a grasp model)
  int input_channels = 4;       // 1 depth, 3 RGB, 4 RGB-D (depth first)
  int channel_size = 32;
  bool dropout = true;          // head dropout
  float dropout_prob = 0.1f;
  VQVAEConfig vqvae;            // vqvae and rginnet: the VQ-VAE's shape and quantiser
  std::string vqvae_checkpoint;         // rginnet: the pretrained VQ-VAE (encoder, pre-VQ conv, codebook frozen)
  std::string decoder_init = "reinit";  // rginnet: reinit (the paper's text) | vqvae (fine-tune the pretrained decoder)
  bool uses_vqvae() const { return arch == "vqvae" || arch == "rginnet"; }
};

class GraspModel : public Module {
 public:
  GraspModel(std::string type, ModelConfig c) : Module(std::move(type)), config(std::move(c)) {}
  virtual GraspOutput forward(const Tensor& x) = 0;  // x [N, C_in, H, W]
  GraspOutput operator()(const Tensor& x) { return forward(x); }
  const ModelConfig config;
};

// conv1-3 (+BN+ReLU) -> middle() -> conv4-5 transposed (+BN+ReLU) -> conv6 -> 4 heads (2x2 conv),
// each head after its own dropout; head activations differ per model.
class EncoderDecoderNet : public GraspModel {
 public:
  EncoderDecoderNet(std::string type, ModelConfig c, bool bounded_heads);
  GraspOutput forward(const Tensor& x) override;

 protected:
  virtual Tensor middle(const Tensor& x) = 0;  // [N, 4cs, H/4, W/4] -> same
  bool bounded_heads_;                         // sigmoid pos, tanh cos/sin (GI-NNet) vs linear
  std::shared_ptr<Conv2d> conv1, conv2, conv3;
  std::shared_ptr<BatchNorm2d> bn1, bn2, bn3, bn4, bn5;
  std::shared_ptr<ConvTranspose2d> conv4, conv5, conv6;
  std::shared_ptr<Conv2d> pos_output, cos_output, sin_output, width_output;
  std::shared_ptr<Dropout> dropout_pos, dropout_cos, dropout_sin, dropout_wid;
};

}  // namespace grasp::nn
