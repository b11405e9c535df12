// Jacquard loader on the real shared files: layout, grasp conversion, whole-image samples.
#include "data/jacquard.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>

#include "data/rect_io.h"
#include "data/sample.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;

TEST(Jacquard, LoadsEightViewsSortedWithPerfectOrStereoDepth) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  const JacquardDataset ds(root);
  ASSERT_EQ(ds.size(), 8u);
  EXPECT_EQ(ds.id(0), "0_1d7830c5d0322518d95aa859a460a9ec");
  EXPECT_EQ(ds.id(7), "4_2f486fc43af412df22ebff72a57eff4");
  EXPECT_EQ(ds.total_rects(), 354u);  // one rectangle per line of the 8 grasp files
  EXPECT_NE(ds.entry(0).depth.string().find("_perfect_depth.tiff"), std::string::npos);
  JacquardOptions stereo;
  stereo.depth = JacquardDepth::kStereo;
  const JacquardDataset st(root, stereo);
  EXPECT_NE(st.entry(0).depth.string().find("_stereo_depth.tiff"), std::string::npos);
  const auto im = ds.images(0);
  EXPECT_EQ(im->rgb.rows, 1024);
  EXPECT_EQ(im->depth.cols, 1024);
  EXPECT_EQ(im->depth.type(), CV_32FC1);
}

TEST(Jacquard, GraspLinesBecomeRectanglesWithFlippedAngle) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  // First line: 532.78999;517.95213;-67.8274;184.5;25.7075
  const auto rects = read_jacquard_rects(root / "1d7830c5d0322518d95aa859a460a9ec/0_1d7830c5d0322518d95aa859a460a9ec_grasps.txt");
  ASSERT_FALSE(rects.empty());
  const GraspRect& r = rects[0];
  EXPECT_NEAR(r.center().r, 517.95213, 1e-9);
  EXPECT_NEAR(r.center().c, 532.78999, 1e-9);
  EXPECT_NEAR(r.length(), 184.5, 1e-9);
  EXPECT_NEAR(r.width(), 25.7075, 1e-9);
  EXPECT_NEAR(r.angle(), 67.8274 * M_PI / 180, 1e-9);
}

TEST(Jacquard, SamplesResizeTheWholeImageAndScaleTheRectangles) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  const JacquardDataset ds(root);
  const Sample s = make_sample(ds, 0);
  ASSERT_EQ(s.input.size(), 4u * 224 * 224);
  ASSERT_EQ(s.gt.size(), ds.rects(0).size());
  // The reference's GT: corners scaled by 224 / 1024, then truncated to integers (its rotate/zoom
  // cast to int even for the identity), so within one pixel of the scaled corner.
  const double scale = 224.0 / 1024.0;
  const GraspRect& src = ds.rects(0)[0];
  const GraspRect& dst = s.gt[0];
  for (size_t j = 0; j < 4; ++j) {
    EXPECT_EQ(dst.pts[j].r, std::trunc(dst.pts[j].r)) << j;
    EXPECT_EQ(dst.pts[j].c, std::trunc(dst.pts[j].c)) << j;
    EXPECT_NEAR(dst.pts[j].r, src.pts[j].r * scale - 0.5, 0.5) << j;
    EXPECT_NEAR(dst.pts[j].c, src.pts[j].c * scale - 0.5, 0.5) << j;
  }
  EXPECT_NEAR(dst.length(), src.length() * scale, 1.5);
  EXPECT_NEAR(dst.angle(), src.angle(), 0.05);
  double pos = 0, mean_rgb = 0;
  for (size_t k = 0; k < 224 * 224; ++k) pos += s.target[k];
  for (size_t k = 224 * 224; k < 4 * 224 * 224; ++k) mean_rgb += s.input[k];
  EXPECT_GT(pos, 0);
  EXPECT_NEAR(mean_rgb / (3 * 224 * 224), 0, 1e-5);
  // Depth channel: whole-image mean removed before the resize, clipped to [-1, 1].
  for (size_t k = 0; k < 224 * 224; ++k) ASSERT_LE(std::abs(s.input[k]), 1.0f);
}
