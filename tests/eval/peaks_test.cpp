// Tests of peak_local_max semantics and detect_grasps: border, threshold, plateaus, spacing, top-k.
#include "eval/peaks.h"

#include <gtest/gtest.h>

#include "eval/detect.h"

#include <random>

using namespace grasp::eval;

namespace {

PeakOptions opts(int d, double threshold, int k = 1) {
  PeakOptions o;
  o.min_distance = d;
  o.threshold_abs = threshold;
  o.num_peaks = k;
  return o;
}

}  // namespace

TEST(MaximumFilter, PadsWithZero) {
  Map m(3, 3, -1.0f);
  m.at(1, 1) = -0.5f;
  const Map out = maximum_filter(m, 1);
  EXPECT_EQ(out.at(0, 0), 0.0f);  // window reaches outside: the zero padding wins
  EXPECT_EQ(out.at(1, 1), -0.5f); // window fully inside
  Map big(5, 5, 0.1f);
  big.at(4, 4) = 0.9f;
  EXPECT_EQ(maximum_filter(big, 2).at(2, 2), 0.9f);
  EXPECT_EQ(maximum_filter(big, 2).at(1, 2), 0.1f);
}

TEST(MaximumFilter, MatchesBruteForceWindowMaximum) {
  std::mt19937 gen(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  Map m(17, 29);
  for (float& v : m.data) v = u(gen);
  for (int radius : {0, 1, 3, 8, 20}) {
    const Map out = maximum_filter(m, radius);
    for (int r = 0; r < m.rows; ++r)
      for (int c = 0; c < m.cols; ++c) {
        float expected = -2.0f;
        for (int dr = -radius; dr <= radius; ++dr)
          for (int dc = -radius; dc <= radius; ++dc) {
            const int rr = r + dr, cc = c + dc;
            const bool inside = rr >= 0 && rr < m.rows && cc >= 0 && cc < m.cols;
            expected = std::max(expected, inside ? m.at(rr, cc) : 0.0f);
          }
        ASSERT_EQ(out.at(r, c), expected) << "radius " << radius << " at " << r << "," << c;
      }
  }
}

TEST(Peaks, SinglePeakIsFoundAtItsPixel) {
  Map m(60, 60, 0.0f);
  m.at(30, 25) = 0.9f;
  const auto p = peak_local_max(m, opts(20, 0.2));
  ASSERT_EQ(p.size(), 1u);
  EXPECT_EQ(p[0].r, 30);
  EXPECT_EQ(p[0].c, 25);
  EXPECT_EQ(p[0].value, 0.9f);
}

TEST(Peaks, PeaksWithinMinDistanceOfTheBorderAreExcluded) {
  Map m(100, 100, 0.0f);
  m.at(19, 50) = 0.9f;  // one row too close to the top
  m.at(50, 80) = 0.8f;  // col 80 = 100 - 20: too close to the right
  EXPECT_TRUE(peak_local_max(m, opts(20, 0.2, 5)).empty());
  PeakOptions keep = opts(20, 0.2, 5);
  keep.exclude_border = false;
  EXPECT_EQ(peak_local_max(m, keep).size(), 2u);

  for (auto [r, c] : {std::pair{20, 50}, std::pair{50, 79}, std::pair{79, 20}}) {  // exactly d from a border
    Map one(100, 100, 0.0f);
    one.at(r, c) = 0.9f;
    const auto p = peak_local_max(one, opts(20, 0.2));
    ASSERT_EQ(p.size(), 1u) << r << "," << c;
    EXPECT_EQ(p[0].r, r);
    EXPECT_EQ(p[0].c, c);
  }
}

TEST(Peaks, ThresholdIsStrict) {
  Map m(50, 50, 0.0f);
  m.at(25, 25) = 0.2f;
  EXPECT_TRUE(peak_local_max(m, opts(20, 0.2)).empty());
  m.at(25, 25) = 0.2001f;
  EXPECT_EQ(peak_local_max(m, opts(20, 0.2)).size(), 1u);
}

TEST(Peaks, NoCandidateGivesNoPeakAndNoGrasp) {
  Map q(50, 50, 0.1f);
  q.at(10, 10) = 0.15f;
  EXPECT_TRUE(peak_local_max(q, opts(20, 0.2)).empty());
  Map angle(50, 50, 0.0f), width(50, 50, 40.0f);
  EXPECT_TRUE(detect_grasps(q, angle, width).empty());
}

TEST(Peaks, ConstantImageIsTrivialAndHasNoPeak) {
  Map m(50, 50, 0.5f);
  EXPECT_TRUE(peak_local_max(m, opts(5, 0.2)).empty());
}

TEST(Peaks, PlateauGivesItsFirstPixelInRasterOrder) {
  Map m(60, 60, 0.0f);
  for (int r = 28; r <= 30; ++r)
    for (int c = 31; c <= 34; ++c) m.at(r, c) = 0.7f;
  const auto p = peak_local_max(m, opts(20, 0.2, 10));
  ASSERT_EQ(p.size(), 1u);  // the rest of the plateau is within d of the accepted pixel
  EXPECT_EQ(p[0].r, 28);
  EXPECT_EQ(p[0].c, 31);
}

TEST(Peaks, EqualSeparatedPeaksComeInRasterOrder) {
  Map m(100, 100, 0.0f);
  m.at(60, 30) = 0.5f;
  m.at(30, 70) = 0.5f;
  const auto p = peak_local_max(m, opts(10, 0.2, 2));
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].r, 30);
  EXPECT_EQ(p[1].r, 60);
  EXPECT_EQ(peak_local_max(m, opts(10, 0.2, 1))[0].r, 30);
}

TEST(Peaks, StrongestFirstAndTopKLimitsTheCount) {
  Map m(120, 120, 0.0f);
  m.at(30, 30) = 0.4f;
  m.at(90, 90) = 0.9f;
  m.at(30, 90) = 0.6f;
  const auto all = peak_local_max(m, opts(10, 0.2, 0));
  ASSERT_EQ(all.size(), 3u);
  EXPECT_EQ(all[0].value, 0.9f);
  EXPECT_EQ(all[1].value, 0.6f);
  EXPECT_EQ(all[2].value, 0.4f);
  EXPECT_EQ(peak_local_max(m, opts(10, 0.2, 2)).size(), 2u);
}

TEST(Peaks, LocalMaximaCloserThanMinDistanceAreSuppressedByTheStrongerOne) {
  // Two maxima 12 px apart with d = 5: both survive the 11x11 max filter; with d = 15 the weaker
  // one is not a local max (the stronger one is in its window).
  Map m(80, 80, 0.0f);
  m.at(40, 30) = 0.9f;
  m.at(40, 42) = 0.8f;
  EXPECT_EQ(peak_local_max(m, opts(5, 0.2, 5)).size(), 2u);
  EXPECT_EQ(peak_local_max(m, opts(15, 0.2, 5)).size(), 1u);
}

TEST(Detect, GraspTakesAngleAndLengthFromTheMapsAndHalfLengthAsWidth) {
  Map q(60, 60, 0.0f), angle(60, 60, 0.0f), width(60, 60, 0.0f);
  q.at(33, 27) = 0.8f;
  angle.at(33, 27) = 0.3f;
  width.at(33, 27) = 50.0f;
  const auto g = detect_grasps(q, angle, width);
  ASSERT_EQ(g.size(), 1u);
  EXPECT_EQ(g[0].center.r, 33);
  EXPECT_EQ(g[0].center.c, 27);
  EXPECT_FLOAT_EQ(g[0].angle, 0.3f);
  EXPECT_EQ(g[0].length, 50.0);
  EXPECT_EQ(g[0].width, 25.0);
  EXPECT_FLOAT_EQ(g[0].quality, 0.8f);
  EXPECT_THROW(detect_grasps(q, Map(10, 10), width), grasp::Error);
}
