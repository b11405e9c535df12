// The grasp loss: the reference's plain means, and the grasp-pixel weighting / angle-width masking options.
#include <gtest/gtest.h>

#include <cmath>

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
