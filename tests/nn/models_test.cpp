// GG-CNN and RGI-NNet: parameter counts, key names, output sizes, freezing and pretrained loading.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <set>

#include "common/safetensors.h"
#include "common/check.h"
#include "nn/info.h"
#include "nn/models/factory.h"
#include "nn/models/ggcnn.h"
#include "nn/models/rginnet.h"
#include "nn/serialize.h"
#include "support/scratch.h"

using namespace grasp;
using namespace grasp::nn;

namespace {

ModelConfig rginnet_config() {
  ModelConfig c;
  c.arch = "rginnet";
  c.input_channels = 3;
  return c;
}

std::set<std::string> state_keys(const Module& m) {
  std::set<std::string> keys;
  for (const auto& [n, t] : m.state_dict()) keys.insert(n);
  return keys;
}

Tensor sum_of_heads(const GraspOutput& o) {
  return ag::add(ag::add(ag::sum(o.pos), ag::sum(o.cos)), ag::add(ag::sum(o.sin), ag::sum(o.width)));
}

bool all_equal(const Tensor& a, const Tensor& b) { return a.to_vector() == b.to_vector(); }

// Euclidean norm of a tensor's values in double; NaN when any value is not finite.
double finite_norm(const Tensor& t) {
  double sq = 0;
  for (float v : t.to_vector()) {
    if (!std::isfinite(v)) return NAN;
    sq += double(v) * v;
  }
  return std::sqrt(sq);
}

Tensor parameter(const Module& m, const std::string& name) {
  for (const auto& [n, p] : m.named_parameters())
    if (n == name) return p;
  ADD_FAILURE() << "no parameter " << name;
  return Tensor::zeros({1});
}

}  // namespace

TEST(GGCNN, ParameterCountAndKeyNames) {
  auto m = make_model(GGCNN::default_config());
  EXPECT_EQ(m->num_parameters(), 62420);  // conv 2624 + 12816 + 1160, convT 584 + 3216 + 41504, heads 516
  const auto keys = state_keys(*m);
  for (const char* k : {"conv1.weight", "conv2.bias", "conv3.weight", "convt1.weight", "convt2.bias", "convt3.weight",
                        "pos_output.weight", "cos_output.bias", "sin_output.weight", "width_output.bias"})
    EXPECT_TRUE(keys.count(k)) << k;
  EXPECT_EQ(keys.size(), 20u);
  ModelConfig rgbd = GGCNN::default_config();
  rgbd.input_channels = 4;
  EXPECT_EQ(make_model(rgbd)->num_parameters(), 62420 + 3 * 32 * 81);
}

TEST(GGCNN, BareNetworkPreservesOnlyMultiplesOfTwelve) {
  EXPECT_EQ(GGCNN::bare_output_size(300), 300);
  EXPECT_EQ(GGCNN::bare_output_size(228), 228);
  EXPECT_EQ(GGCNN::bare_output_size(224), 228);
  EXPECT_EQ(GGCNN::bare_output_size(225), 228);
  for (int s = 12; s <= 312; ++s) EXPECT_EQ(GGCNN::bare_output_size(s) == s, s % 12 == 0) << s;
  // The formula agrees with the layers run without the padding.
  GGCNN m(GGCNN::default_config());
  ag::NoGradGuard ng;
  for (int s : {224, 225, 226, 230, 300}) {
    Tensor y = Tensor::zeros({1, 1, s, s});
    for (Layer* l : std::vector<Layer*>{m.conv1.get(), m.conv2.get(), m.conv3.get(), m.convt1.get(), m.convt2.get(),
                                        m.convt3.get(), m.pos_output.get()})
      y = (*l)(y);
    EXPECT_EQ(y.size(2), GGCNN::bare_output_size(s)) << s;
  }
}

TEST(GGCNN, OutputsMatchTheInputSize) {
  auto m = make_model(GGCNN::default_config());
  m->eval();
  ag::NoGradGuard ng;
  for (auto [h, w] : std::vector<std::pair<int, int>>{{300, 300}, {224, 224}, {37, 50}, {5, 12}}) {
    GraspOutput o = m->forward(Tensor::ones({2, 1, h, w}));
    for (const Tensor* t : {&o.pos, &o.cos, &o.sin, &o.width}) EXPECT_EQ(t->shape(), (Shape{2, 1, h, w})) << h << "x" << w;
  }
}

TEST(GGCNN, NonMultipleInputIsZeroPaddedThenCropped) {
  auto m = make_model(GGCNN::default_config());
  m->eval();
  ag::NoGradGuard ng;
  std::mt19937_64 gen(3);
  const Tensor x = Tensor::randn({1, 1, 224, 224}, gen);
  Tensor padded = Tensor::zeros({1, 1, 228, 228});
  for (int r = 0; r < 224; ++r)
    for (int c = 0; c < 224; ++c) padded.data()[r * 228 + c] = x.data()[r * 224 + c];
  const GraspOutput small = m->forward(x), big = m->forward(padded);
  ASSERT_EQ(big.pos.shape(), (Shape{1, 1, 228, 228}));
  double worst = 0;
  for (int r = 0; r < 224; ++r)
    for (int c = 0; c < 224; ++c)
      worst = std::max(worst, std::fabs(double(small.width.data()[r * 224 + c]) - big.width.data()[r * 228 + c]));
  EXPECT_LT(worst, 1e-5);
}

TEST(GGCNN, GradientReachesTheFirstLayerThroughThePadding) {
  auto m = std::make_shared<GGCNN>(GGCNN::default_config());
  std::mt19937_64 gen(4);
  Tensor x = Tensor::randn({1, 1, 40, 40}, gen);
  x.set_requires_grad(true);
  sum_of_heads(m->forward(x)).backward();
  ASSERT_TRUE(x.grad().defined());
  EXPECT_EQ(x.grad().shape(), x.shape());
  ASSERT_TRUE(m->conv1->weight.grad().defined());
  // 40 is no multiple of 12, so the forward pads to 48 and crops back: a real gradient, finite and
  // not zero, must still arrive at the input and the first layer's weights.
  const double input_norm = finite_norm(x.grad()), conv1_norm = finite_norm(m->conv1->weight.grad());
  EXPECT_TRUE(std::isfinite(input_norm)) << input_norm;
  EXPECT_TRUE(std::isfinite(conv1_norm)) << conv1_norm;
  EXPECT_GT(input_norm, 0.0);
  EXPECT_GT(conv1_norm, 0.0);
}

TEST(Factory, KnowsAllArchitectures) {
  const auto names = grasp_architectures();
  for (const char* n : {"ginnet", "grconvnet", "ggcnn", "rginnet"})
    EXPECT_NE(std::find(names.begin(), names.end(), n), names.end()) << n;
  ModelConfig bad;
  bad.arch = "nope";
  EXPECT_THROW(make_model(bad), Error);
}

TEST(RGINNet, TrainableParametersAreDecoderAndGINNet) {
  auto m = make_model(rginnet_config());
  EXPECT_EQ(num_trainable_parameters(*m), 879695);  // GI-NNet(3 ch) 589,708 + decoder 289,987
  EXPECT_EQ(m->num_parameters(), 879695 + 363840 + 8256);
  for (const auto& [name, p] : trainable_parameters(*m))
    EXPECT_TRUE(name.rfind("vqvae._decoder.", 0) == 0 || name.rfind("ginnet.", 0) == 0) << name;
}

TEST(RGINNet, KeyNamesUseVqvaeAndGinnetPrefixes) {
  auto m = std::make_shared<RGINNet>(rginnet_config());
  const auto keys = state_keys(*m);
  for (const char* k : {"vqvae._encoder._conv_1.weight", "vqvae._encoder._residual_stack._layers.1._block.3.weight",
                        "vqvae._pre_vq_conv.bias", "vqvae._vq_vae._embedding.weight", "vqvae._vq_vae._ema_w",
                        "vqvae._vq_vae._ema_cluster_size", "vqvae._decoder._conv_trans_2.bias", "ginnet.conv1.weight",
                        "ginnet.inception5.conv_cat4.bias", "ginnet.bni5.num_batches_tracked"})
    EXPECT_TRUE(keys.count(k)) << k;
  EXPECT_EQ(parameter(*m->ginnet, "conv1.weight").shape(), (Shape{32, 3, 9, 9}));
  ModelConfig four = rginnet_config();
  four.input_channels = 4;
  EXPECT_THROW(make_model(four), Error);
}

TEST(RGINNet, FrozenPartsGetNoGradientDecoderAndGINNetDo) {
  auto m = std::make_shared<RGINNet>(rginnet_config());
  m->train();
  const Tensor codebook_before = m->vqvae->vq->embedding->weight.clone();
  std::mt19937_64 gen(5);
  Tensor x = Tensor::randn({2, 3, 32, 32}, gen);
  GraspOutput out = m->forward(x);
  EXPECT_EQ(out.pos.shape(), (Shape{2, 1, 32, 32}));
  sum_of_heads(out).backward();
  for (const auto& [name, p] : m->vqvae->encoder->named_parameters()) EXPECT_FALSE(p.grad().defined()) << name;
  for (const auto& [name, p] : m->vqvae->pre_vq_conv->named_parameters()) EXPECT_FALSE(p.grad().defined()) << name;
  for (const auto& [name, p] : m->vqvae->decoder->named_parameters()) EXPECT_TRUE(p.grad().defined()) << name;
  for (const auto& [name, p] : m->ginnet->named_parameters()) EXPECT_TRUE(p.grad().defined()) << name;
  // The EMA codebook never moves in train mode (ema_updates_enabled is its only guard), and the
  // frozen encoder reports eval mode.
  EXPECT_TRUE(m->vqvae->vq->is_training());
  EXPECT_TRUE(all_equal(m->vqvae->vq->embedding->weight, codebook_before));
  EXPECT_TRUE(all_equal(m->vqvae->vq->ema_cluster_size, Tensor::zeros({512})));
  EXPECT_FALSE(m->vqvae->encoder->is_training());
  EXPECT_TRUE(m->ginnet->is_training());
}

// RGI-NNet's lean path (nearest codes only, no loss or statistics) is the VQ-VAE's reconstruction.
TEST(RGINNet, ForwardIsGINNetOfTheVQVAEReconstruction) {
  auto m = std::make_shared<RGINNet>(rginnet_config());
  m->eval();
  std::mt19937_64 gen(9);
  const Tensor x = Tensor::randn({2, 3, 32, 32}, gen);
  const Tensor direct = m->ginnet->forward(m->vqvae->forward(x).reconstruction).pos;
  const Tensor lean = m->forward(x).pos;
  EXPECT_TRUE(all_equal(lean, direct));
  // and it takes the codes, not z: a codebook moved far away changes the output
  float* cb = m->vqvae->vq->embedding->weight.data();
  for (int64_t i = 0; i < m->vqvae->vq->embedding->weight.numel(); ++i) cb[i] += 3.f;
  EXPECT_FALSE(all_equal(m->forward(x).pos, lean));
}

TEST(RGINNet, DecoderIsReinitialisedStandardNormal) {
  auto m = std::make_shared<RGINNet>(rginnet_config());
  const Tensor w = m->vqvae->decoder->conv_trans_1->weight;  // 131,072 values
  double s = 0, s2 = 0;
  for (float v : w.to_vector()) s += v, s2 += double(v) * v;
  const double mean = s / w.numel(), var = s2 / w.numel() - mean * mean;
  EXPECT_NEAR(mean, 0.0, 0.02);
  EXPECT_NEAR(var, 1.0, 0.03);
  for (float v : m->vqvae->decoder->conv_1->bias.to_vector()) EXPECT_EQ(v, 0.f);
}

TEST(RGINNet, LoadsPretrainedVQVAEAndOptionallyKeepsTheDecoder) {
  VQVAE pretrained;
  const grasp::testing::Scratch scratch("rginnet_vqvae");
  const auto path = scratch / "vqvae.safetensors";
  SafeTensorsFile file;
  file.tensors = stored_state(pretrained);
  write_safetensors(path, file);

  RGINNet reinit(rginnet_config());
  reinit.load_pretrained_vqvae(path);
  EXPECT_TRUE(all_equal(reinit.vqvae->encoder->conv_1->weight, pretrained.encoder->conv_1->weight));
  EXPECT_TRUE(all_equal(reinit.vqvae->vq->embedding->weight, pretrained.vq->embedding->weight));
  EXPECT_FALSE(all_equal(reinit.vqvae->decoder->conv_1->weight, pretrained.decoder->conv_1->weight));
  EXPECT_FALSE(reinit.vqvae->encoder->conv_1->weight.requires_grad());

  RGINNetOptions keep;
  keep.reinit_decoder = false;
  RGINNet finetune(rginnet_config(), keep);
  finetune.load_pretrained_vqvae(path);
  EXPECT_TRUE(all_equal(finetune.vqvae->decoder->conv_1->weight, pretrained.decoder->conv_1->weight));
  EXPECT_TRUE(finetune.vqvae->decoder->conv_1->weight.requires_grad());

  file.tensors.erase("_pre_vq_conv.bias");
  write_safetensors(path, file);
  try {
    finetune.load_pretrained_vqvae(path);
    ADD_FAILURE() << "a missing key should throw";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("_pre_vq_conv.bias"), std::string::npos) << e.what();
  }
}

namespace {

// GI-NNet with the per-head forward the fused training path replaces: the encoder, middle and
// decoder as EncoderDecoderNet::forward runs them, then each head its own dropout_conv2d.
class PerHeadGINNet : public GINNet {
 public:
  using GINNet::GINNet;
  GraspOutput per_head_forward(const Tensor& x) {
    Tensor h = (*bn1)((*conv1)(x));
    h = (*bn2)((*conv2)(h));
    h = (*bn3)((*conv3)(h));
    h = middle(h);
    h = (*bn4)((*conv4)(h));
    h = (*bn5)((*conv5)(h));
    h = (*conv6)(h);
    auto head = [&](Dropout& d, Conv2d& c) {
      return ag::dropout_conv2d(h, d.p, true, generator(), c.weight, c.bias, {c.config.stride, c.config.padding});
    };
    GraspOutput o;
    o.pos = ag::sigmoid(head(*dropout_pos, *pos_output));
    o.cos = ag::tanh(head(*dropout_cos, *cos_output));
    o.sin = ag::tanh(head(*dropout_sin, *sin_output));
    o.width = head(*dropout_wid, *width_output);
    return o;
  }
};

}  // namespace

// Training runs the four heads as one 4-channel dropout_conv2d: the same outputs, generator draws
// and (to rounding) gradients as four heads each with its own dropout and 2x2 conv.
TEST(GINNet, FusedTrainingHeadsEqualFourHeadsWithTheirOwnDropout) {
  ModelConfig c;
  c.channel_size = 8;
  c.dropout_prob = 0.3f;
  PerHeadGINNet net(c);
  net.train();
  std::mt19937_64 data(5);
  const Tensor x = Tensor::randn({2, 4, 32, 32}, data);
  const std::mt19937_64 start = generator();
  const GraspOutput fused = net.forward(x);
  sum_of_heads(fused).backward();
  std::vector<std::vector<float>> fused_grads;
  for (const auto& [name, p] : net.named_parameters()) fused_grads.push_back(p.grad().to_vector());
  const std::mt19937_64 after_fused = generator();
  for (auto& [name, p] : net.named_parameters()) p.zero_grad();

  generator() = start;
  const GraspOutput heads = net.per_head_forward(x);
  sum_of_heads(heads).backward();
  EXPECT_TRUE(generator() == after_fused) << "the same generator draws";
  for (auto [a, b] : {std::pair{fused.pos, heads.pos}, {fused.cos, heads.cos}, {fused.sin, heads.sin},
                      {fused.width, heads.width}}) {
    ASSERT_EQ(a.shape(), b.shape());
    EXPECT_TRUE(all_equal(a, b));
  }
  // Each parameter's gradient to rounding, relative to the largest gradient of the network (the
  // biases before batch norm have a true gradient of 0: theirs is rounding noise either way).
  double largest = 0;
  for (const auto& [name, p] : net.named_parameters())
    for (float v : p.grad().to_vector()) largest = std::max(largest, std::abs(double(v)));
  ASSERT_GT(largest, 0.0);
  size_t i = 0;
  for (const auto& [name, p] : net.named_parameters()) {
    const std::vector<float> g = p.grad().to_vector(), f = fused_grads[i++];
    double diff = 0;
    for (size_t k = 0; k < g.size(); ++k) diff = std::max(diff, std::abs(double(f[k]) - g[k]));
    EXPECT_LE(diff, 1e-5 * largest) << name;
  }
}
