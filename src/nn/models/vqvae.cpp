// VQ-VAE encoder, decoder and EMA vector quantiser.
#include "nn/models/vqvae.h"

#include <cmath>
#include <utility>

#include "common/check.h"
#include "nn/init.h"

namespace grasp::nn {

Residual::Residual(int c, int r) : Layer("Residual") {
  auto seq = std::make_shared<Sequential>();
  seq->add(ReLU());
  seq->add(std::make_shared<Conv2d>(Conv2dConfig{c, r, 3, 1, 1, /*bias=*/false}));
  seq->add(ReLU());
  seq->add(std::make_shared<Conv2d>(Conv2dConfig{r, c, 1, 1, 0, /*bias=*/false}));
  block = register_module("_block", seq);
}

Tensor Residual::forward(const Tensor& x) { return ag::add(x, (*block)(x)); }

ResidualStack::ResidualStack(int c, int r, int n) : Layer("ResidualStack") {
  GRASP_CHECK(n >= 0, "ResidualStack: number of layers must be >= 0, got ", n);
  layers = register_module("_layers", std::make_shared<Sequential>());
  for (int i = 0; i < n; ++i) layers->add(std::make_shared<Residual>(c, r));
}

Tensor ResidualStack::forward(const Tensor& x) { return ag::relu((*layers)(x)); }

std::string ResidualStack::describe() const { return str_cat("ResidualStack(", layers->layers().size(), " layers)"); }

VQEncoder::VQEncoder(const VQVAEConfig& c) : Layer("VQEncoder") {
  const int h = c.num_hiddens;
  GRASP_CHECK(c.in_channels > 0 && h >= 2 && c.num_residual_hiddens > 0,
              "VQEncoder: expected positive in_channels, num_hiddens >= 2 and num_residual_hiddens, got ", c.in_channels,
              ", ", h, ", ", c.num_residual_hiddens);
  conv_1 = register_module("_conv_1", std::make_shared<Conv2d>(Conv2dConfig{c.in_channels, h / 2, 4, 2, 1}));
  conv_2 = register_module("_conv_2", std::make_shared<Conv2d>(Conv2dConfig{h / 2, h, 4, 2, 1}));
  conv_3 = register_module("_conv_3", std::make_shared<Conv2d>(Conv2dConfig{h, h, 3, 1, 1}));
  residual_stack = register_module("_residual_stack",
                                   std::make_shared<ResidualStack>(h, c.num_residual_hiddens, c.num_residual_layers));
}

Tensor VQEncoder::forward(const Tensor& x) {
  Tensor h = ag::relu((*conv_1)(x));  // [N, hid/2, H/2, W/2]
  h = ag::relu((*conv_2)(h));          // [N, hid, H/4, W/4]
  h = (*conv_3)(h);
  return (*residual_stack)(h);
}

VQDecoder::VQDecoder(const VQVAEConfig& c) : Layer("VQDecoder") {
  const int h = c.num_hiddens;
  conv_1 = register_module("_conv_1", std::make_shared<Conv2d>(Conv2dConfig{c.embedding_dim, h, 3, 1, 1}));
  residual_stack = register_module("_residual_stack",
                                   std::make_shared<ResidualStack>(h, c.num_residual_hiddens, c.num_residual_layers));
  conv_trans_1 = register_module("_conv_trans_1", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{h, h / 2, 4, 2, 1}));
  conv_trans_2 =
      register_module("_conv_trans_2", std::make_shared<ConvTranspose2d>(ConvTranspose2dConfig{h / 2, c.in_channels, 4, 2, 1}));
}

Tensor VQDecoder::forward(const Tensor& x) {
  Tensor h = (*conv_1)(x);             // [N, hid, h, w]
  h = (*residual_stack)(h);
  h = ag::relu((*conv_trans_1)(h));    // [N, hid/2, 2h, 2w]
  return (*conv_trans_2)(h);           // [N, C_in, 4h, 4w]
}

Embedding::Embedding(int count, int dim) : Module("Embedding") {
  weight = register_buffer("weight", Tensor::empty({count, dim}));
  init::normal(weight, 0.f, 1.f);
}

VectorQuantizerEMA::VectorQuantizerEMA(const VQVAEConfig& c)
    : Layer("VectorQuantizerEMA"),
      num_embeddings(c.num_embeddings),
      embedding_dim(c.embedding_dim),
      commitment_cost(c.commitment_cost),
      decay(c.decay),
      epsilon(c.epsilon) {
  GRASP_CHECK(c.num_embeddings > 0 && c.embedding_dim > 0, "VectorQuantizerEMA: expected positive codebook size and dim, got ",
              c.num_embeddings, " and ", c.embedding_dim);
  GRASP_CHECK(c.decay >= 0.f && c.decay < 1.f && c.epsilon > 0.f, "VectorQuantizerEMA: expected decay in [0, 1) and epsilon > 0, got ",
              c.decay, " and ", c.epsilon);
  embedding = register_module("_embedding", std::make_shared<Embedding>(c.num_embeddings, c.embedding_dim));
  ema_cluster_size = register_buffer("_ema_cluster_size", Tensor::zeros({c.num_embeddings}));
  ema_w = register_buffer("_ema_w", Tensor::empty({c.num_embeddings, c.embedding_dim}));
  init::normal(ema_w, 0.f, 1.f);
}

QuantizerOutput VectorQuantizerEMA::quantize(const Tensor& z) {
  GRASP_CHECK(z.dim() == 4 && z.size(1) == embedding_dim, "VectorQuantizerEMA: input should be [N, ", embedding_dim,
              ", h, w], got ", z.shape());
  const int64_t n = z.size(0), h = z.size(2), w = z.size(3), d = embedding_dim, k = num_embeddings;
  const int64_t m = n * h * w;
  Tensor flat = ag::permute(z.detach(), {0, 2, 3, 1}).reshape({m, d});  // [M, D]
  QuantizerOutput out;
  Tensor q = ag::quantize_rows(flat, embedding->weight, &out.indices);  // [M, D], before the EMA update
  q = ag::permute(q.reshape({n, h, w, d}), {0, 3, 1, 2});                       // [N, D, h, w]

  std::vector<double> counts(static_cast<size_t>(k), 0.0);
  for (int64_t i : out.indices) counts[i] += 1.0;
  if (is_training() && ema_updates_enabled) ema_update(flat, out.indices, counts);

  out.loss = ag::mul(ag::mse_loss(z, q), commitment_cost);
  out.quantized = ag::straight_through(z, q);
  double entropy = 0.0;
  for (double c : counts) {
    const double p = c / static_cast<double>(m);
    entropy -= p * std::log(p + 1e-10);
  }
  out.perplexity = Tensor::scalar(static_cast<float>(std::exp(entropy)));
  return out;
}

Tensor VectorQuantizerEMA::nearest(const Tensor& z) const {
  GRASP_CHECK(z.dim() == 4 && z.size(1) == embedding_dim, "VectorQuantizerEMA::nearest: input should be [N, ",
              embedding_dim, ", h, w], got ", z.shape());
  GRASP_CHECK(!z.requires_grad(), "VectorQuantizerEMA::nearest: z requires grad; quantize() passes it straight through");
  const int64_t n = z.size(0), h = z.size(2), w = z.size(3), d = embedding_dim;
  Tensor flat = ag::permute(z, {0, 2, 3, 1}).reshape({n * h * w, d});  // [M, D]
  Tensor q = ag::quantize_rows(flat, embedding->weight, nullptr);       // [M, D]
  return ag::permute(q.reshape({n, h, w, d}), {0, 3, 1, 2});           // [N, D, h, w]
}

void VectorQuantizerEMA::ema_update(const Tensor& flat, const std::vector<int64_t>& idx, const std::vector<double>& counts) {
  const int64_t k = num_embeddings, d = embedding_dim, m = static_cast<int64_t>(idx.size());
  float* sizes = ema_cluster_size.data();
  double total = 0.0;
  for (int64_t j = 0; j < k; ++j) {
    sizes[j] = static_cast<float>(decay * sizes[j] + (1.0 - decay) * counts[j]);
    total += sizes[j];
  }
  for (int64_t j = 0; j < k; ++j) sizes[j] = static_cast<float>((sizes[j] + epsilon) / (total + k * epsilon) * total);

  std::vector<double> dw(static_cast<size_t>(k * d), 0.0);  // encodings^T z: sum of the z rows per code
  const float* zf = flat.data();
  for (int64_t i = 0; i < m; ++i)
    for (int64_t c = 0; c < d; ++c) dw[idx[i] * d + c] += zf[i * d + c];
  float* ew = ema_w.data();
  float* codebook = embedding->weight.data();
  for (int64_t j = 0; j < k; ++j)
    for (int64_t c = 0; c < d; ++c) {
      const int64_t at = j * d + c;
      ew[at] = static_cast<float>(decay * ew[at] + (1.0 - decay) * dw[at]);
      codebook[at] = ew[at] / sizes[j];
    }
}

Tensor VectorQuantizerEMA::forward(const Tensor& z) {
  last_ = quantize(z);
  return last_.quantized;
}

QuantizerOutput VectorQuantizerEMA::take_last_output() {
  GRASP_CHECK(last_.quantized.defined(), "VectorQuantizerEMA: take_last_output() needs a forward() call before it");
  return std::exchange(last_, QuantizerOutput{});
}

std::string VectorQuantizerEMA::describe() const {
  return str_cat("VectorQuantizerEMA(K=", num_embeddings, ", D=", embedding_dim, ", beta=", commitment_cost, ", decay=", decay, ", codebook in buffers)");
}

int VectorQuantizerEMA::count_dead_codes(double threshold) const {
  const float* sizes = ema_cluster_size.data();
  int dead = 0;
  for (int64_t j = 0; j < num_embeddings; ++j) dead += sizes[j] < threshold;
  return dead;
}

int VectorQuantizerEMA::restart_dead_codes(const Tensor& z, double threshold, std::mt19937_64& gen) {
  GRASP_CHECK(z.dim() == 4 && z.size(1) == embedding_dim, "VectorQuantizerEMA::restart_dead_codes: expected z [N, ",
              embedding_dim, ", h, w], got ", z.shape());
  const int64_t d = embedding_dim;
  const Tensor flat = ag::permute(z.detach(), {0, 2, 3, 1}).reshape({z.size(0) * z.size(2) * z.size(3), d});  // [M, D]
  const int64_t m = flat.size(0);
  std::uniform_int_distribution<int64_t> pick(0, m - 1);
  float* sizes = ema_cluster_size.data();
  float* ew = ema_w.data();
  float* codebook = embedding->weight.data();
  const float* zf = flat.data();
  int moved = 0;
  for (int64_t j = 0; j < num_embeddings; ++j) {
    if (sizes[j] >= threshold) continue;
    const int64_t r = pick(gen);
    for (int64_t c = 0; c < d; ++c) codebook[j * d + c] = ew[j * d + c] = zf[r * d + c];
    sizes[j] = 1.f;
    ++moved;
  }
  return moved;
}

VQVAE::VQVAE(VQVAEConfig c) : Module("VQVAE"), config(c) {
  encoder = register_module("_encoder", std::make_shared<VQEncoder>(config));
  pre_vq_conv = register_module("_pre_vq_conv", std::make_shared<Conv2d>(Conv2dConfig{config.num_hiddens, config.embedding_dim, 1}));
  vq = register_module("_vq_vae", std::make_shared<VectorQuantizerEMA>(config));
  decoder = register_module("_decoder", std::make_shared<VQDecoder>(config));
}

VQVAEOutput VQVAE::forward(const Tensor& x) {
  GRASP_CHECK(x.dim() == 4 && x.size(1) == config.in_channels && x.size(2) % 4 == 0 && x.size(3) % 4 == 0,
              "VQVAE: input should be [N, ", config.in_channels, ", H, W] with H and W multiples of 4, got ", x.shape());
  Tensor z = (*pre_vq_conv)((*encoder)(x));  // [N, D, H/4, W/4]
  Tensor q = (*vq)(z);
  QuantizerOutput qo = vq->take_last_output();
  VQVAEOutput out;
  out.z = z;
  out.vq_loss = qo.loss;
  out.reconstruction = (*decoder)(q);  // [N, C_in, H, W]
  out.perplexity = qo.perplexity;
  out.indices = std::move(qo.indices);
  return out;
}

Tensor VQVAE::loss(const VQVAEOutput& out, const Tensor& x) const {
  GRASP_CHECK(config.data_variance > 0.f, "VQVAE: data_variance must be positive, got ", config.data_variance);
  return ag::add(ag::mul(ag::mse_loss(out.reconstruction, x), 1.f / config.data_variance), out.vq_loss);
}

}  // namespace grasp::nn
