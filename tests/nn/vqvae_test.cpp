// VQ-VAE: parameter counts and key names, nearest-code quantisation, straight-through gradients,
// EMA codebook updates (train mode only) and a few plain SGD steps that lower the loss.
#include <gtest/gtest.h>

#include <cmath>
#include <set>

#include "common/check.h"
#include "nn/info.h"
#include "nn/models/vqvae.h"

using namespace grasp;
using namespace grasp::nn;

namespace {

VQVAEConfig tiny_codebook(int k, int d) {
  VQVAEConfig c;
  c.num_embeddings = k;
  c.embedding_dim = d;
  return c;
}

std::vector<int64_t> brute_force_nearest(const Tensor& z_nchw, const Tensor& codebook) {
  const int64_t n = z_nchw.size(0), d = z_nchw.size(1), hw = z_nchw.size(2) * z_nchw.size(3), k = codebook.size(0);
  std::vector<int64_t> idx;
  for (int64_t b = 0; b < n; ++b)
    for (int64_t p = 0; p < hw; ++p) {
      double best = 1e300;
      int64_t bi = -1;
      for (int64_t j = 0; j < k; ++j) {
        double dist = 0;
        for (int64_t c = 0; c < d; ++c) {
          const double diff = z_nchw.data()[(b * d + c) * hw + p] - codebook.data()[j * d + c];
          dist += diff * diff;
        }
        if (dist < best) best = dist, bi = j;
      }
      idx.push_back(bi);
    }
  return idx;
}

// p -= lr * grad for every trainable parameter (no optimizer state).
void sgd_step(Module& m, float lr) {
  ag::NoGradGuard ng;
  for (auto& [name, p] : trainable_parameters(m)) {
    if (!p.grad().defined()) continue;
    float* v = p.data();
    const float* g = p.grad().data();
    for (int64_t i = 0; i < p.numel(); ++i) v[i] -= lr * g[i];
  }
}

}  // namespace

TEST(VQVAE, ParameterCountsAndKeyNames) {
  VQVAE m;
  EXPECT_EQ(m.encoder->num_parameters(), 363840);
  EXPECT_EQ(m.pre_vq_conv->num_parameters(), 8256);
  EXPECT_EQ(m.vq->embedding->weight.numel(), 32768);
  EXPECT_EQ(m.vq->ema_w.numel(), 32768);
  EXPECT_EQ(m.vq->num_parameters(), 0);  // codebook and EMA sums are buffers: no optimizer sees them
  EXPECT_EQ(m.decoder->num_parameters(), 289987);
  EXPECT_EQ(num_trainable_parameters(m), 363840 + 8256 + 289987);
  std::set<std::string> keys;
  for (const auto& [n, t] : m.state_dict()) keys.insert(n);
  for (const char* k : {"_encoder._conv_1.weight", "_encoder._conv_2.bias", "_encoder._conv_3.weight",
                        "_encoder._residual_stack._layers.0._block.1.weight",
                        "_encoder._residual_stack._layers.1._block.3.weight", "_pre_vq_conv.weight",
                        "_vq_vae._embedding.weight", "_vq_vae._ema_cluster_size", "_vq_vae._ema_w", "_decoder._conv_1.bias",
                        "_decoder._residual_stack._layers.1._block.1.weight", "_decoder._conv_trans_1.weight",
                        "_decoder._conv_trans_2.bias"})
    EXPECT_TRUE(keys.count(k)) << k;
  EXPECT_FALSE(keys.count("_encoder._residual_stack._layers.0._block.1.bias"));  // residual convs have no bias
  EXPECT_EQ(keys.size(), 25u);  // encoder 6 + 4, pre-VQ 2, quantiser 3, decoder 6 + 4
}

TEST(VQVAE, ShapesAndInputChecks) {
  VQVAE m;
  m.eval();
  ag::NoGradGuard ng;
  VQVAEOutput out = m.forward(Tensor::zeros({2, 3, 24, 16}));
  EXPECT_EQ(out.reconstruction.shape(), (Shape{2, 3, 24, 16}));
  EXPECT_EQ(out.indices.size(), 2u * 6 * 4);
  EXPECT_EQ(out.vq_loss.numel(), 1);
  EXPECT_THROW(m.forward(Tensor::zeros({1, 3, 30, 32})), Error);
  EXPECT_THROW(m.forward(Tensor::zeros({1, 4, 32, 32})), Error);
}

TEST(VectorQuantizer, PicksTheNearestCodeAndComputesTheCommitmentLoss) {
  VectorQuantizerEMA vq(tiny_codebook(16, 3));
  vq.eval();
  std::mt19937_64 gen(11);
  const Tensor z = Tensor::randn({2, 3, 4, 5}, gen);
  QuantizerOutput out = vq.quantize(z);
  EXPECT_EQ(out.indices, brute_force_nearest(z, vq.embedding->weight));
  ASSERT_EQ(out.quantized.shape(), z.shape());
  double sq = 0;
  for (int64_t b = 0; b < 2; ++b)
    for (int64_t p = 0; p < 20; ++p)
      for (int64_t c = 0; c < 3; ++c) {
        const float code = vq.embedding->weight.data()[out.indices[b * 20 + p] * 3 + c];
        const int64_t at = (b * 3 + c) * 20 + p;
        EXPECT_NEAR(out.quantized.data()[at], code, 1e-6);
        sq += std::pow(double(z.data()[at]) - code, 2);
      }
  EXPECT_NEAR(out.loss.item(), 0.25 * sq / z.numel(), 1e-5);
  // Perplexity = exp(entropy of the code histogram).
  std::vector<double> counts(16, 0);
  for (auto i : out.indices) counts[i] += 1;
  double h = 0;
  for (double c : counts)
    if (c > 0) h -= c / 40 * std::log(c / 40);
  EXPECT_NEAR(out.perplexity.item(), std::exp(h), 1e-4);
}

TEST(VectorQuantizer, StraightThroughPassesTheGradientUnchanged) {
  VectorQuantizerEMA vq(tiny_codebook(8, 4));
  vq.eval();
  std::mt19937_64 gen(12);
  Tensor z = Tensor::randn({1, 4, 3, 3}, gen);
  z.set_requires_grad(true);
  const Tensor r = Tensor::randn({1, 4, 3, 3}, gen);
  ag::sum(ag::mul(vq.quantize(z).quantized, r)).backward();
  ASSERT_TRUE(z.grad().defined());
  for (int64_t i = 0; i < z.numel(); ++i) EXPECT_FLOAT_EQ(z.grad().data()[i], r.data()[i]);
}

TEST(VQVAE, ReconstructionGradientReachesTheEncoder) {
  VQVAE m;
  m.train();
  std::mt19937_64 gen(13);
  const Tensor x = Tensor::randn({1, 3, 16, 16}, gen);
  VQVAEOutput out = m.forward(x);
  ag::mse_loss(out.reconstruction, x).backward();  // no VQ loss: only the straight-through path
  for (const auto& [name, p] : m.encoder->named_parameters()) {
    ASSERT_TRUE(p.grad().defined()) << name;
    double norm = 0;
    for (float g : p.grad().to_vector()) norm += std::fabs(g);
    EXPECT_GT(norm, 0.0) << name;
  }
  EXPECT_TRUE(m.pre_vq_conv->weight.grad().defined());
  EXPECT_FALSE(m.vq->embedding->weight.grad().defined());
}

TEST(VectorQuantizer, EmaUpdatesTheCodebookInTrainModeOnly) {
  VQVAEConfig c = tiny_codebook(6, 2);
  VectorQuantizerEMA vq(c);
  std::mt19937_64 gen(14);
  const Tensor z = Tensor::randn({1, 2, 4, 4}, gen);
  const Tensor codebook0 = vq.embedding->weight.clone(), ema_w0 = vq.ema_w.clone();

  vq.eval();
  vq.quantize(z);
  EXPECT_EQ(vq.embedding->weight.to_vector(), codebook0.to_vector());
  EXPECT_EQ(vq.ema_w.to_vector(), ema_w0.to_vector());
  for (float s : vq.ema_cluster_size.to_vector()) EXPECT_EQ(s, 0.f);

  vq.train();
  vq.ema_updates_enabled = false;
  vq.quantize(z);
  EXPECT_EQ(vq.embedding->weight.to_vector(), codebook0.to_vector());

  vq.ema_updates_enabled = true;
  const QuantizerOutput out = vq.quantize(z);
  EXPECT_EQ(out.indices, brute_force_nearest(z, codebook0));  // codes chosen before the update
  // Expected: n = 0.01 counts, smoothed; dw = 0.99 dw0 + 0.01 sum(z of code); codebook = dw / n.
  std::vector<double> counts(6, 0), sums(12, 0);
  for (int64_t p = 0; p < 16; ++p) {
    const auto j = out.indices[p];
    counts[j] += 1;
    for (int c2 = 0; c2 < 2; ++c2) sums[j * 2 + c2] += z.data()[c2 * 16 + p];
  }
  double total = 0;
  for (double& n : counts) total += (n *= 0.01);
  for (int j = 0; j < 6; ++j) {
    const double n = (counts[j] + 1e-5) / (total + 6 * 1e-5) * total;
    EXPECT_NEAR(vq.ema_cluster_size.data()[j], n, 1e-6);
    for (int c2 = 0; c2 < 2; ++c2) {
      const double dw = 0.99 * ema_w0.data()[j * 2 + c2] + 0.01 * sums[j * 2 + c2];
      EXPECT_NEAR(vq.ema_w.data()[j * 2 + c2], dw, 1e-5);
      EXPECT_NEAR(vq.embedding->weight.data()[j * 2 + c2], dw / n, 1e-3 * std::max(1.0, std::fabs(dw / n)));
    }
  }
}

TEST(VQVAE, PlainSgdStepsLowerTheLoss) {
  manual_seed(21);
  VQVAE m;
  m.train();
  // Smooth random images [4, 3, 32, 32]: per-channel sums of two random plane waves.
  std::mt19937_64 gen(22);
  std::uniform_real_distribution<float> u(-1.f, 1.f);
  Tensor x = Tensor::empty({4, 3, 32, 32});
  for (int64_t bc = 0; bc < 12; ++bc) {
    const float a = u(gen), b = u(gen), ph = 3 * u(gen);
    for (int r = 0; r < 32; ++r)
      for (int c = 0; c < 32; ++c) x.data()[bc * 1024 + r * 32 + c] = 0.5f * std::sin(0.2f * (a * r + b * c) + ph);
  }
  std::vector<float> losses;
  for (int step = 0; step < 8; ++step) {
    m.zero_grad();
    VQVAEOutput out = m.forward(x);
    Tensor loss = m.loss(out, x);
    losses.push_back(loss.item());
    loss.backward();
    sgd_step(m, 0.05f);
  }
  EXPECT_LT(losses.back(), 0.7f * losses.front()) << "first " << losses.front() << ", last " << losses.back();
}

// Five EMA steps with decay 0.9 against a float64 recomputation that carries its own state: chosen
// codes, cluster sizes, code sums and codebook stay within float rounding of the double path, and
// the commitment loss and perplexity of every step match their formulas.
TEST(VectorQuantizer, EmaStepsMatchAFloat64Recomputation) {
  VQVAEConfig c = tiny_codebook(5, 3);
  c.decay = 0.9f;
  c.commitment_cost = 0.4f;
  VectorQuantizerEMA vq(c);
  vq.train();
  const int k = 5, d = 3;
  const std::vector<float> ema_w0 = vq.ema_w.to_vector(), codebook0 = vq.embedding->weight.to_vector();
  std::vector<double> n(k, 0.0), dw(ema_w0.begin(), ema_w0.end()), e(codebook0.begin(), codebook0.end());
  std::mt19937_64 gen(31);
  for (int step = 0; step < 5; ++step) {
    const Tensor z = Tensor::randn({2, d, 3, 2}, gen);  // M = 12 vectors
    const int64_t hw = 6, m = 12;
    const QuantizerOutput out = vq.quantize(z);
    std::vector<double> counts(k, 0.0), sums(k * d, 0.0);
    double sq = 0;
    for (int64_t b = 0; b < 2; ++b)
      for (int64_t p = 0; p < hw; ++p) {
        double best = 1e300;
        int bi = -1;
        for (int j = 0; j < k; ++j) {
          double dist = 0;
          for (int ch = 0; ch < d; ++ch) dist += std::pow(z.data()[(b * d + ch) * hw + p] - e[j * d + ch], 2);
          if (dist < best) best = dist, bi = j;
        }
        ASSERT_EQ(out.indices[b * hw + p], bi) << "step " << step;
        counts[bi] += 1;
        sq += best;
        for (int ch = 0; ch < d; ++ch) sums[bi * d + ch] += z.data()[(b * d + ch) * hw + p];
      }
    EXPECT_NEAR(out.loss.item(), 0.4 * sq / (m * d), 1e-5) << "step " << step;  // beta * MSE(z, q before update)
    double h = 0;
    for (double cnt : counts)
      if (cnt > 0) h -= cnt / m * std::log(cnt / m);
    EXPECT_NEAR(out.perplexity.item(), std::exp(h), 1e-4) << "step " << step;
    double total = 0;
    for (int j = 0; j < k; ++j) total += (n[j] = 0.9 * n[j] + 0.1 * counts[j]);
    for (int j = 0; j < k; ++j) {
      n[j] = (n[j] + 1e-5) / (total + k * 1e-5) * total;
      for (int ch = 0; ch < d; ++ch) {
        dw[j * d + ch] = 0.9 * dw[j * d + ch] + 0.1 * sums[j * d + ch];
        e[j * d + ch] = dw[j * d + ch] / n[j];
      }
    }
    for (int j = 0; j < k; ++j) {
      EXPECT_NEAR(vq.ema_cluster_size.data()[j], n[j], 1e-6 * std::max(1.0, n[j])) << "step " << step << " code " << j;
      for (int ch = 0; ch < d; ++ch) {
        EXPECT_NEAR(vq.ema_w.data()[j * d + ch], dw[j * d + ch], 1e-5 * std::max(1.0, std::fabs(dw[j * d + ch])));
        // A code never chosen has a tiny smoothed size: its codebook row is large and float-relative.
        EXPECT_NEAR(vq.embedding->weight.data()[j * d + ch], e[j * d + ch], 1e-4 * std::max(1.0, std::fabs(e[j * d + ch])))
            << "step " << step << " code " << j;
      }
    }
  }
}

// Codes whose EMA cluster size is below the threshold move onto rows of z (codebook = _ema_w = that
// row, size 1); live codes are untouched; a zero threshold moves nothing; the count is returned.
TEST(VectorQuantizer, DeadCodeRestartMovesOnlyDeadCodesOntoEncoderOutputs) {
  VectorQuantizerEMA vq(tiny_codebook(6, 2));
  float* sizes = vq.ema_cluster_size.data();
  const std::vector<float> size0 = {5.f, 0.f, 2.f, 0.5f, 1.f, 0.99f};  // dead below 1: codes 1, 3, 5
  std::copy(size0.begin(), size0.end(), sizes);
  const std::vector<float> codebook0 = vq.embedding->weight.to_vector(), ema_w0 = vq.ema_w.to_vector();
  EXPECT_EQ(vq.count_dead_codes(1.0), 3);
  EXPECT_EQ(vq.count_dead_codes(0.0), 0);

  std::mt19937_64 gen(41);
  const Tensor z = Tensor::randn({1, 2, 2, 2}, gen);  // 4 rows (z[:, :, y, x])
  std::mt19937_64 none(7);
  EXPECT_EQ(vq.restart_dead_codes(z, 0.0, none), 0);
  EXPECT_EQ(vq.embedding->weight.to_vector(), codebook0);

  EXPECT_EQ(vq.restart_dead_codes(z, 1.0, gen), 3);
  EXPECT_EQ(vq.count_dead_codes(1.0), 0);
  auto is_row_of_z = [&](int j) {
    for (int p = 0; p < 4; ++p)
      if (vq.embedding->weight.data()[j * 2] == z.data()[p] && vq.embedding->weight.data()[j * 2 + 1] == z.data()[4 + p])
        return true;
    return false;
  };
  for (int j = 0; j < 6; ++j) {
    const bool dead = size0[j] < 1.f;
    for (int ch = 0; ch < 2; ++ch) {
      const float now = vq.embedding->weight.data()[j * 2 + ch];
      if (dead) {
        EXPECT_EQ(vq.ema_w.data()[j * 2 + ch], now) << j;
      } else {
        EXPECT_EQ(now, codebook0[j * 2 + ch]) << "live code " << j << " moved";
        EXPECT_EQ(vq.ema_w.data()[j * 2 + ch], ema_w0[j * 2 + ch]) << j;
      }
    }
    EXPECT_EQ(is_row_of_z(j), dead) << j;
    EXPECT_EQ(sizes[j], dead ? 1.f : size0[j]) << j;
  }
  // The moved codes are now the nearest codes of the rows they copied: they get used.
  vq.eval();
  const QuantizerOutput out = vq.quantize(z);
  std::set<int64_t> used(out.indices.begin(), out.indices.end());
  int restarted_in_use = 0;
  for (int j : {1, 3, 5}) restarted_in_use += used.count(j);
  EXPECT_GE(restarted_in_use, 1);
  EXPECT_THROW(vq.restart_dead_codes(Tensor::zeros({1, 3, 2, 2}), 1.0, gen), Error);
}
