// resize_reference against values worked out by hand from the scikit-image / scipy definitions.
#include "data/resize_reference.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/check.h"

using namespace grasp;
using namespace grasp::data;

namespace {

// numpy 'reflect' (scipy 'mirror'): d c b | a b c d | c b a.
int reflect101(int i, int n) {
  while (i < 0 || i >= n) i = i < 0 ? -i : 2 * (n - 1) - i;
  return i;
}

}  // namespace

TEST(ResizeReference, KernelIsScipysTruncatedNormalisedGaussian) {
  const double sigma = (1024.0 / 224.0 - 1) / 2;  // the Jacquard 1024 -> 224 anti-aliasing sigma
  const std::vector<double> w = reference_gaussian_kernel(sigma);
  ASSERT_EQ(w.size(), 8u);  // radius int(4 * 1.786 + 0.5) = 7
  double sum = w[0];
  for (size_t k = 1; k < w.size(); ++k) {
    sum += 2 * w[k];
    EXPECT_NEAR(w[k] / w[0], std::exp(-0.5 * k * k / (sigma * sigma)), 1e-14) << k;
  }
  EXPECT_NEAR(sum, 1.0, 1e-15);
  EXPECT_EQ(reference_gaussian_kernel(0.0).size(), 0u);           // sigma 0: the axis is not filtered
  EXPECT_EQ(reference_gaussian_kernel(0.1).size(), 1u);           // radius int(0.9) = 0: a copy
  EXPECT_EQ(reference_gaussian_kernel(1.5).size(), 7u);           // radius int(6.5) = 6
}

// 8 x 1 -> 2 x 1: sigma (4 - 1) / 2 = 1.5 along the rows (none along the single column), filtered
// with the 'reflect' extension (the edge sample is not repeated), then sampled at rows 1.5 and 5.5.
TEST(ResizeReference, ShrinkFiltersWithReflectBoundaryThenInterpolatesPixelCentres) {
  const float v[8] = {10, 0, 0, 0, 0, 0, 2, 5};
  cv::Mat img(8, 1, CV_32FC1);
  for (int r = 0; r < 8; ++r) img.at<float>(r, 0) = v[r];
  const std::vector<double> w = reference_gaussian_kernel(1.5);
  double f[8];
  for (int i = 0; i < 8; ++i) {
    f[i] = 0;
    for (int k = -6; k <= 6; ++k) f[i] += w[std::abs(k)] * v[reflect101(i + k, 8)];
  }
  const cv::Mat out = resize_reference(img, {1, 2});
  ASSERT_EQ(out.type(), CV_32FC1);
  ASSERT_EQ(out.rows, 2);
  EXPECT_NEAR(out.at<float>(0, 0), 0.5 * (f[1] + f[2]), 1e-6);
  EXPECT_NEAR(out.at<float>(1, 0), 0.5 * (f[5] + f[6]), 1e-6);
  // With the edge repeated ('symmetric') the first output would be larger by a visible amount.
  double g1 = 0, g2 = 0;
  for (int k = -6; k <= 6; ++k) {
    const auto sym = [](int i) { return i < 0 ? -i - 1 : (i >= 8 ? 15 - i : i); };
    g1 += w[std::abs(k)] * v[sym(1 + k)], g2 += w[std::abs(k)] * v[sym(2 + k)];
  }
  EXPECT_GT(std::abs(0.5 * (g1 + g2) - out.at<float>(0, 0)), 1e-3);
}

// 2 x 2 -> 4 x 4 (no filter when enlarging): coordinates (k + 0.5) / 2 - 0.5 = -0.25, 0.25, 0.75,
// 1.25; -0.25 mirrors to 0.25 and the neighbour past the last sample is the first one.
TEST(ResizeReference, EnlargeUsesGridModeCoordinatesAndMirrorsOutside) {
  cv::Mat img(2, 2, CV_32FC1);
  img.at<float>(0, 0) = 0, img.at<float>(0, 1) = 4, img.at<float>(1, 0) = 8, img.at<float>(1, 1) = 16;
  const cv::Mat out = resize_reference(img, {4, 4});
  const auto lerp = [](double a, double b, double t) { return (1 - t) * a + t * b; };
  // Per axis: sample position -> (value at index 0 weight, value at index 1 weight).
  const double t[4] = {0.25, 0.25, 0.75, 0.75};  // weight of index 1 at -0.25, 0.25, 0.75, 1.25
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) {
      const double top = lerp(0, 4, t[x]), bottom = lerp(8, 16, t[x]);
      EXPECT_NEAR(out.at<float>(y, x), lerp(top, bottom, t[y]), 1e-6) << y << "," << x;
    }
}

// uint8 in, uint8 out: values clipped to the input range and truncated (astype(uint8)), channels
// never mixed.
TEST(ResizeReference, Uint8ChannelsStaySeparateAndTruncate) {
  cv::Mat img(64, 64, CV_8UC3, cv::Scalar(255, 0, 100));
  for (int r = 0; r < 64; ++r)
    for (int c = 32; c < 64; ++c) img.at<cv::Vec3b>(r, c)[2] = 101;
  const cv::Mat out = resize_reference(img, {16, 16});
  ASSERT_EQ(out.type(), CV_8UC3);
  for (int r = 0; r < 16; ++r)
    for (int c = 0; c < 16; ++c) {
      const cv::Vec3b p = out.at<cv::Vec3b>(r, c);
      EXPECT_GE(p[0], 254);  // a constant 255 channel stays at the top (clip), at most 1 below
      EXPECT_EQ(p[1], 0);
      EXPECT_TRUE(p[2] == 100 || p[2] == 101 || p[2] == 99) << int(p[2]);
      if (c < 6) EXPECT_LE(p[2], 100);   // far left of the step: never above the left value
      if (c > 9) EXPECT_GE(p[2], 100);   // far right: at least truncated from near 101
    }
  EXPECT_THROW(resize_reference(cv::Mat(4, 4, CV_16UC1), {2, 2}), Error);
}
