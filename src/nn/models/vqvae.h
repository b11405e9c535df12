// VQ-VAE with an EMA codebook (REFERENCE.md §3.2; the PyTorch VQ-VAE tutorial layout and key names).
#pragma once
#include <random>
#include <vector>

#include "nn/layers.h"
#include "nn/models/vqvae_config.h"

namespace grasp::nn {

// x + _block(x), _block = Sequential(ReLU, conv3x3 C->R no bias, ReLU, conv1x1 R->C no bias).
class Residual : public Layer {
 public:
  Residual(int channels, int residual_hiddens);
  Tensor forward(const Tensor& x) override;
  std::shared_ptr<Sequential> block;  // "_block"
};

// _layers.0 .. _layers.{n-1} (Residual), then ReLU.
class ResidualStack : public Layer {
 public:
  ResidualStack(int channels, int residual_hiddens, int layers);
  Tensor forward(const Tensor& x) override;
  std::string describe() const override;
  std::shared_ptr<Sequential> layers;  // "_layers" (a ModuleList in PyTorch: children "0", "1", ...)
};

// [N, C_in, H, W] -> [N, hiddens, H/4, W/4]: _conv_1 (k4 s2 p1, ReLU), _conv_2 (k4 s2 p1, ReLU),
// _conv_3 (k3 p1), _residual_stack.
class VQEncoder : public Layer {
 public:
  explicit VQEncoder(const VQVAEConfig& c);
  Tensor forward(const Tensor& x) override;
  std::shared_ptr<Conv2d> conv_1, conv_2, conv_3;
  std::shared_ptr<ResidualStack> residual_stack;
};

// [N, D, h, w] -> [N, C_in, 4h, 4w]: _conv_1 (k3 p1), _residual_stack, _conv_trans_1 (k4 s2 p1, ReLU),
// _conv_trans_2 (k4 s2 p1, no output activation).
class VQDecoder : public Layer {
 public:
  explicit VQDecoder(const VQVAEConfig& c);
  Tensor forward(const Tensor& x) override;
  std::shared_ptr<Conv2d> conv_1;
  std::shared_ptr<ResidualStack> residual_stack;
  std::shared_ptr<ConvTranspose2d> conv_trans_1, conv_trans_2;
};

// Holds the codebook as "weight" [K, D] (the key of torch.nn.Embedding).
class Embedding : public Module {
 public:
  Embedding(int count, int dim);
  Tensor weight;  // [K, D] buffer
};

struct QuantizerOutput {
  Tensor loss;        // [] commitment_cost * MSE(z, sg[q])
  Tensor quantized;   // [N, D, h, w], value q, gradient passed straight through to z
  Tensor perplexity;  // [] exp(entropy of the code usage in this batch)
  std::vector<int64_t> indices;  // M nearest codes, in (n, y, x) order
};

// EMA vector quantiser. The codebook (_embedding.weight), the EMA code sums (_ema_w) and the EMA
// cluster sizes (_ema_cluster_size) are all buffers: they appear in state_dict() under the PyTorch
// tutorial's names (so a converted state dict loads), but never in parameters(), so no optimizer
// built from parameters() can touch them and they never require gradients. This matches PyTorch's
// behaviour: the EMA variant reaches the codebook only through detach(), and only the EMA update
// (training mode, ema_updates_enabled) changes it.
class VectorQuantizerEMA : public Layer {
 public:
  explicit VectorQuantizerEMA(const VQVAEConfig& c);  // codebook and _ema_w ~ N(0, 1), sizes 0
  // z [N, D, h, w]. In training mode (and with ema_updates_enabled) the EMA update runs after the
  // codes are chosen: sizes n <- decay n + (1 - decay) counts, Laplace-smoothed; dw <- decay dw +
  // (1 - decay) sum of the z assigned to each code; codebook = dw / n.
  QuantizerOutput quantize(const Tensor& z);
  // The nearest codebook rows of z [N, D, h, w] as [N, D, h, w]: quantize()'s `quantized` without the
  // loss, the statistics or the EMA update. For a frozen encoder (RGI-NNet): z must not require grad.
  Tensor nearest(const Tensor& z) const;
  // quantize(), returning `quantized`; the rest of that call waits in take_last_output() (so the
  // call can go through Layer::operator() and be traced).
  Tensor forward(const Tensor& z) override;
  QuantizerOutput take_last_output();
  std::string describe() const override;
  // Dead-code restart: every code whose EMA cluster size is below `threshold` moves onto a row of
  // z ([N, D, h, w], rows drawn uniformly with `gen`): codebook = _ema_w = that row, size 1.
  // Returns how many codes moved.
  int restart_dead_codes(const Tensor& z, double threshold, std::mt19937_64& gen);
  int count_dead_codes(double threshold) const;  // EMA cluster size below threshold

  const int num_embeddings, embedding_dim;
  const float commitment_cost, decay, epsilon;
  bool ema_updates_enabled = true;  // false keeps the codebook fixed even in training mode
  std::shared_ptr<Embedding> embedding;  // "_embedding"
  Tensor ema_cluster_size;               // [K] "_ema_cluster_size"
  Tensor ema_w;                          // [K, D] "_ema_w"

 private:
  void ema_update(const Tensor& flat, const std::vector<int64_t>& idx, const std::vector<double>& counts);
  QuantizerOutput last_;
};

struct VQVAEOutput {
  Tensor z;               // [N, D, H/4, W/4] the pre-VQ encoding
  Tensor vq_loss;         // []
  Tensor reconstruction;  // [N, C_in, H, W]
  Tensor perplexity;      // []
  std::vector<int64_t> indices;
};

// _encoder -> _pre_vq_conv (1x1 hiddens -> D) -> _vq_vae -> _decoder. H and W must be multiples of 4.
class VQVAE : public Module {
 public:
  explicit VQVAE(VQVAEConfig c = {});
  VQVAEOutput forward(const Tensor& x);  // x [N, C_in, H, W]
  // Training loss: MSE(reconstruction, x) / data_variance + vq_loss -> [].
  Tensor loss(const VQVAEOutput& out, const Tensor& x) const;

  const VQVAEConfig config;
  std::shared_ptr<VQEncoder> encoder;          // "_encoder"
  std::shared_ptr<Conv2d> pre_vq_conv;         // "_pre_vq_conv"
  std::shared_ptr<VectorQuantizerEMA> vq;      // "_vq_vae"
  std::shared_ptr<VQDecoder> decoder;          // "_decoder"
};

}  // namespace grasp::nn
