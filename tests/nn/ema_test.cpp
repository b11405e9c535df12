// The mean teacher's weights: a gradient-free copy, then exactly the EMA formula after k updates.
#include <gtest/gtest.h>

#include <cmath>

#include "autograd/tensor.h"
#include "common/check.h"
#include "nn/ema.h"
#include "nn/models/factory.h"

using namespace grasp;
using namespace grasp::nn;

namespace {

std::shared_ptr<GraspModel> small_ginnet(uint64_t seed) {
  manual_seed(seed);
  ModelConfig c;
  c.channel_size = 4;
  return make_model(c);
}

// A stand-in for an optimizer step: every parameter moved by a seeded amount.
void perturb(Module& m, uint64_t seed) {
  std::mt19937_64 gen(seed);
  for (auto& [name, p] : m.named_parameters()) {
    const Tensor d = Tensor::randn(p.shape(), gen, 0.f, 0.1f);
    float* v = p.data();
    for (int64_t i = 0; i < p.numel(); ++i) v[i] += d.data()[i];
  }
  for (auto& [name, b] : m.named_buffers())
    if (!m.is_integer_buffer(name)) b.fill_(static_cast<float>(seed % 7) + 0.5f);
}

}  // namespace

TEST(Ema, TeacherStartsAsACopyWithoutGradientsAndFollowsTheFormula) {
  auto student = small_ginnet(1), teacher = small_ginnet(2);
  init_teacher(*teacher, *student);
  for (const auto& [name, p] : teacher->named_parameters()) EXPECT_FALSE(p.requires_grad()) << name;
  for (const auto& [name, p] : student->named_parameters()) EXPECT_TRUE(p.requires_grad()) << name;
  const NamedTensors sp0 = student->state_dict(), tp0 = teacher->state_dict();
  for (size_t i = 0; i < sp0.size(); ++i) EXPECT_EQ(tp0[i].second.to_vector(), sp0[i].second.to_vector()) << sp0[i].first;

  // The formula, computed here in double from the student's values after each step.
  const float decay = 0.9f;
  std::vector<std::vector<double>> expected;
  for (const auto& [name, p] : teacher->named_parameters()) {
    const auto v = p.to_vector();
    expected.emplace_back(v.begin(), v.end());
  }
  const int k = 5;
  for (int step = 1; step <= k; ++step) {
    perturb(*student, static_cast<uint64_t>(step));
    ema_update(*teacher, *student, decay);
    const NamedTensors sp = student->named_parameters();
    for (size_t i = 0; i < sp.size(); ++i) {
      const auto s = sp[i].second.to_vector();
      for (size_t j = 0; j < s.size(); ++j) expected[i][j] = decay * expected[i][j] + (1.0 - decay) * s[j];
    }
  }
  const NamedTensors tp = teacher->named_parameters();
  double worst = 0;
  for (size_t i = 0; i < tp.size(); ++i) {
    const auto t = tp[i].second.to_vector();
    for (size_t j = 0; j < t.size(); ++j) worst = std::max(worst, std::abs(t[j] - expected[i][j]));
  }
  EXPECT_LT(worst, 1e-5) << "teacher = decay^k theta_0 + sum (1 - decay) decay^(k-i) theta_i";
  // Far from the student (decay 0.9 over 5 steps keeps 59 % of the start), and not the start either.
  const auto t0 = tp.front().second.to_vector(), s0 = student->named_parameters().front().second.to_vector();
  EXPECT_NE(t0, s0);
  // Buffers (batch-norm running statistics) are the student's.
  const NamedTensors tb = teacher->named_buffers(), sb = student->named_buffers();
  for (size_t i = 0; i < tb.size(); ++i) EXPECT_EQ(tb[i].second.to_vector(), sb[i].second.to_vector()) << tb[i].first;
}

TEST(Ema, TheTeacherGetsNoGradientFromALossThroughIt) {
  auto student = small_ginnet(1), teacher = small_ginnet(1);
  init_teacher(*teacher, *student);
  std::mt19937_64 gen(3);
  const Tensor x = Tensor::randn({1, 4, 32, 32}, gen);
  const GraspOutput out = teacher->forward(x);
  EXPECT_FALSE(out.pos.requires_grad()) << "nothing in the teacher's graph asks for a gradient";
  for (const auto& [name, p] : teacher->named_parameters()) EXPECT_FALSE(p.grad().defined()) << name;
}

TEST(Ema, DecayZeroCopiesOneKeepsAndOtherArchitecturesAreRefused) {
  auto student = small_ginnet(1), teacher = small_ginnet(2);
  init_teacher(*teacher, *student);
  perturb(*student, 9);
  const auto before = teacher->named_parameters().front().second.to_vector();
  ema_update(*teacher, *student, 1.0f);
  EXPECT_EQ(teacher->named_parameters().front().second.to_vector(), before);
  ema_update(*teacher, *student, 0.0f);
  EXPECT_EQ(teacher->named_parameters().front().second.to_vector(), student->named_parameters().front().second.to_vector());
  EXPECT_THROW(ema_update(*teacher, *student, 1.5f), Error);
  ModelConfig other;
  other.channel_size = 8;
  auto wide = make_model(other);
  EXPECT_THROW(init_teacher(*wide, *student), Error);
}
