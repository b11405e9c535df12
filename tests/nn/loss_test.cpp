// The grasp loss: the reference's plain means, and the grasp-pixel weighting / angle-width masking options.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "common/check.h"
#include "nn/loss.h"

using namespace grasp;
using namespace grasp::nn;
using ag::Tensor;

namespace {
// One 4x4 image: a 2x2 grasp region (quality 1, cos 0.6, sin 0.8, width 0.5) in the top-left corner.
Tensor target_with_grasp(bool with_grasp = true) {
  Tensor t = Tensor::zeros({1, 4, 4, 4});
  if (!with_grasp) return t;
  const float values[4] = {1.f, 0.6f, 0.8f, 0.5f};
  for (int c = 0; c < 4; ++c)
    for (int y = 0; y < 2; ++y)
      for (int x = 0; x < 2; ++x) t.data()[(c * 4 + y) * 4 + x] = values[c];
  return t;
}

// A prediction map [1, 1, 4, 4]: `inside` on the grasp region, `outside` elsewhere.
Tensor map(float inside, float outside, bool requires_grad = false) {
  Tensor m = Tensor::full({1, 1, 4, 4}, outside);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 2; ++x) m.data()[y * 4 + x] = inside;
  m.set_requires_grad(requires_grad);
  return m;
}

double huber(double d) { return std::fabs(d) < 1 ? 0.5 * d * d : std::fabs(d) - 0.5; }
}  // namespace

TEST(GraspLoss, DefaultIsThePlainMeanOfEachTerm) {
  const Tensor t = target_with_grasp();
  GraspOutput p{map(0.5f, 0.25f), map(0.f, 0.f), map(0.f, 0.f), map(2.5f, 0.f)};
  const GraspLoss l = grasp_loss(p, t);
  EXPECT_NEAR(l.pos.item(), (4 * huber(0.5) + 12 * huber(0.25)) / 16, 1e-6);
  EXPECT_NEAR(l.cos.item(), 4 * huber(0.6) / 16, 1e-6);
  EXPECT_NEAR(l.sin.item(), 4 * huber(0.8) / 16, 1e-6);
  EXPECT_NEAR(l.width.item(), 4 * huber(2.0) / 16, 1e-6);
  EXPECT_NEAR(l.total.item(), l.pos.item() + l.cos.item() + l.sin.item() + l.width.item(), 1e-6);
}

TEST(GraspLoss, GraspPixelWeightIsAWeightedMean) {
  const Tensor t = target_with_grasp();
  GraspOutput p{map(0.5f, 0.25f), map(0.f, 0.3f), map(0.f, 0.f), map(0.f, 0.f)};
  GraspLossOptions o;
  o.grasp_pixel_weight = 10.f;
  const GraspLoss l = grasp_loss(p, t, o);
  const double den = 10 * 4 + 12;
  EXPECT_NEAR(l.pos.item(), (10 * 4 * huber(0.5) + 12 * huber(0.25)) / den, 1e-6);
  EXPECT_NEAR(l.cos.item(), (10 * 4 * huber(0.6) + 12 * huber(0.3)) / den, 1e-6);
  o.kind = "mse";
  EXPECT_NEAR(grasp_loss(p, t, o).pos.item(), (10 * 4 * 0.25 + 12 * 0.0625) / den, 1e-6);
}

TEST(GraspLoss, AngleAndWidthOnGraspsIgnoreTheBackground) {
  const Tensor t = target_with_grasp();
  GraspLossOptions o;
  o.angle_width_on_grasps = true;
  GraspOutput near{map(1.f, 0.f), map(0.5f, 0.f), map(0.7f, 0.f), map(0.4f, 0.f)};
  GraspOutput far{map(1.f, 0.f), map(0.5f, 3.f), map(0.7f, -2.f), map(0.4f, 9.f)};  // only the background differs
  const GraspLoss a = grasp_loss(near, t, o), b = grasp_loss(far, t, o);
  EXPECT_NEAR(a.cos.item(), huber(0.1), 1e-6);  // the mean over the 4 grasp pixels
  EXPECT_NEAR(a.width.item(), huber(0.1), 1e-6);
  EXPECT_FLOAT_EQ(a.cos.item(), b.cos.item());
  EXPECT_FLOAT_EQ(a.sin.item(), b.sin.item());
  EXPECT_FLOAT_EQ(a.width.item(), b.width.item());
  EXPECT_FLOAT_EQ(a.pos.item(), b.pos.item());
  // without the option the background counts
  EXPECT_GT(grasp_loss(far, t).width.item(), grasp_loss(near, t).width.item() + 1.f);
  // and the background of the width map gets no gradient
  GraspOutput g{map(1.f, 0.f), map(0.f, 0.f), map(0.f, 0.f), map(0.f, 5.f, true)};
  grasp_loss(g, t, o).total.backward();
  const float* gw = g.width.grad().data();
  EXPECT_NE(gw[0], 0.f);
  EXPECT_EQ(gw[15], 0.f);
}

TEST(GraspLoss, NoGraspInTheBatchGivesZeroAngleAndWidthTerms) {
  const Tensor t = target_with_grasp(false);
  GraspLossOptions o;
  o.angle_width_on_grasps = true;
  GraspOutput p{map(0.2f, 0.2f), map(1.f, 1.f), map(1.f, 1.f), map(1.f, 1.f, true)};
  const GraspLoss l = grasp_loss(p, t, o);
  EXPECT_EQ(l.width.item(), 0.f);
  EXPECT_GT(l.pos.item(), 0.f);
  l.total.backward();
  for (int64_t i = 0; i < 16; ++i) EXPECT_EQ(p.width.grad().data()[i], 0.f);
}

TEST(GraspLoss, BadOptionsAreErrors) {
  const Tensor t = target_with_grasp();
  GraspOutput p{map(0, 0), map(0, 0), map(0, 0), map(0, 0)};
  GraspLossOptions o;
  o.grasp_pixel_weight = 0.f;
  EXPECT_THROW(grasp_loss(p, t, o), Error);
  o = {};
  o.kind = "l1";
  EXPECT_THROW(grasp_loss(p, t, o), Error);
}

// Data-parallel shards: with the whole batch's denominators, the shards' losses (every term) and
// their gradients add up to the whole batch's, weighted or not; a shard without grasp pixels
// contributes nothing to angle and width, even though the batch has some.
TEST(GraspLoss, ShardsWithTheWholeBatchsDenominatorsAddUpToTheWholeBatch) {
  // Three images [3, ., 4, 4]: a grasp in images 0 and 2, none in image 1.
  const Tensor one = target_with_grasp(), none = target_with_grasp(false);
  std::vector<float> tv = one.to_vector(), nv = none.to_vector();
  std::vector<float> all = tv;
  all.insert(all.end(), nv.begin(), nv.end());
  all.insert(all.end(), tv.begin(), tv.end());
  const Tensor whole_t = Tensor::from_vector({3, 4, 4, 4}, all);
  auto predictions = [](int64_t n, float shift) {
    std::vector<Tensor> maps;
    for (int m = 0; m < 4; ++m) {
      Tensor p = Tensor::empty({n, 1, 4, 4});
      for (int64_t i = 0; i < p.numel(); ++i) p.data()[i] = 0.1f * static_cast<float>((i * 7 + m * 3) % 11) + shift;
      p.set_requires_grad(true);
      maps.push_back(p);
    }
    return maps;
  };
  for (const bool weighted : {false, true}) {
    SCOPED_TRACE(weighted ? "grasp_pixel_weight 5, angle_width_on_grasps" : "plain means");
    GraspLossOptions o;
    if (weighted) {
      o.grasp_pixel_weight = 5.f;
      o.angle_width_on_grasps = true;
    }
    const auto pw = predictions(3, 0.f);
    const GraspLoss whole = grasp_loss({pw[0], pw[1], pw[2], pw[3]}, whole_t, o);
    whole.total.backward();
    const GraspLossDenominators d = grasp_loss_denominators(whole_t, o);
    // Shards [0, 1) and [1, 3): the same predictions, split.
    double pos = 0, cos = 0, sin = 0, width = 0, own_means = 0;
    std::vector<std::vector<float>> grads(4);
    for (const auto& [from, to] : std::vector<std::pair<int64_t, int64_t>>{{0, 1}, {1, 3}}) {
      const int64_t plane = 16;
      std::vector<Tensor> ps;
      for (int m = 0; m < 4; ++m) {
        std::vector<float> v(pw[m].data() + from * plane, pw[m].data() + to * plane);
        Tensor p = Tensor::from_vector({to - from, 1, 4, 4}, v);
        p.set_requires_grad(true);
        ps.push_back(p);
      }
      std::vector<float> tshard(all.begin() + from * 64, all.begin() + to * 64);
      const GraspLoss part = grasp_loss({ps[0], ps[1], ps[2], ps[3]}, Tensor::from_vector({to - from, 4, 4, 4}, tshard), o, &d);
      part.total.backward();
      own_means += grasp_loss({ps[0], ps[1], ps[2], ps[3]}, Tensor::from_vector({to - from, 4, 4, 4}, tshard), o).total.item();
      pos += part.pos.item();
      cos += part.cos.item();
      sin += part.sin.item();
      width += part.width.item();
      for (int m = 0; m < 4; ++m) {
        const auto g = ps[m].grad().to_vector();
        grads[m].insert(grads[m].end(), g.begin(), g.end());
      }
    }
    EXPECT_NEAR(pos, whole.pos.item(), 1e-6);
    EXPECT_NEAR(cos, whole.cos.item(), 1e-6);
    EXPECT_NEAR(sin, whole.sin.item(), 1e-6);
    EXPECT_NEAR(width, whole.width.item(), 1e-6);
    for (int m = 0; m < 4; ++m) {
      const auto g = pw[m].grad().to_vector();
      ASSERT_EQ(g.size(), grads[m].size());
      for (size_t i = 0; i < g.size(); ++i) EXPECT_NEAR(grads[m][i], g[i], 1e-7) << "map " << m << " value " << i;
    }
    // Without them each shard's loss is its own mean: their sum is not the whole batch's loss.
    EXPECT_GT(std::fabs(own_means - whole.total.item()), 0.1) << own_means << " vs " << whole.total.item();
  }
}

// Image weights (self-training's pseudo-labelled images): image n's pixel weights times w[n] in each
// weighted mean, so weight 0 leaves an image out, equal weights change nothing, and 2:1 counts one
// image twice.
TEST(GraspLoss, ImageWeightsWeighEachImageInTheMeans) {
  const Tensor a = target_with_grasp();
  Tensor b = target_with_grasp();
  std::vector<float> both = a.to_vector();
  for (int i = 0; i < 16; ++i) b.data()[i + 16] = 0.2f;  // image 1: another cos map (its angle differs)
  const std::vector<float> bv = b.to_vector();
  both.insert(both.end(), bv.begin(), bv.end());
  const Tensor t2 = Tensor::from_vector({2, 4, 4, 4}, both);
  auto preds = [](int64_t n) {
    std::vector<Tensor> p;
    for (int m = 0; m < 4; ++m) p.push_back(Tensor::full({n, 1, 4, 4}, 0.1f * static_cast<float>(m + 1)));
    return GraspOutput{p[0], p[1], p[2], p[3]};
  };
  for (const bool weighted : {false, true}) {
    SCOPED_TRACE(weighted ? "grasp_pixel_weight 5, angle_width_on_grasps" : "plain means");
    GraspLossOptions o;
    if (weighted) {
      o.grasp_pixel_weight = 5.f;
      o.angle_width_on_grasps = true;
    }
    const std::vector<float> one_zero = {1.f, 0.f}, equal = {0.5f, 0.5f}, two_one = {2.f, 1.f};
    const double only_a = grasp_loss(preds(1), a, o).cos.item(), only_b = grasp_loss(preds(1), b, o).cos.item();
    ASSERT_GT(std::fabs(only_a - only_b), 1e-3);  // the two images' cos terms differ
    EXPECT_NEAR(grasp_loss(preds(2), t2, o, nullptr, &one_zero).cos.item(), only_a, 1e-6);
    EXPECT_NEAR(grasp_loss(preds(2), t2, o, nullptr, &equal).total.item(), grasp_loss(preds(2), t2, o).total.item(), 1e-6);
    // Both images have the same denominators, so 2:1 is (2 a + b) / 3.
    EXPECT_NEAR(grasp_loss(preds(2), t2, o, nullptr, &two_one).cos.item(), (2 * only_a + only_b) / 3, 1e-6);
    const GraspLossDenominators d1 = grasp_loss_denominators(t2, o), d2 = grasp_loss_denominators(t2, o, &two_one);
    EXPECT_NEAR(d2.quality, 1.5 * d1.quality, 1e-9);
  }
  const std::vector<float> wrong = {1.f};
  EXPECT_THROW(grasp_loss(preds(2), t2, {}, nullptr, &wrong), Error);
  const std::vector<float> negative = {1.f, -1.f};
  EXPECT_THROW(grasp_loss_denominators(t2, {}, &negative), Error);
}
