// Jacquard preprocessing parity with the reference pipeline's golden inputs and targets
// (golden/jacquard_inputs_targets.safetensors: whole 1024 x 1024 views resized to 224 by skimage).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "common/safetensors.h"
#include "data/jacquard.h"
#include "data/rect_io.h"
#include "data/resize_reference.h"
#include "data/sample.h"
#include "support/compare.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;
using grasp::testing::index_of_max_abs_diff;
using grasp::testing::max_abs_diff;

namespace {

constexpr size_t kSize = 224, kPlane = kSize * kSize;

// The views the fixture holds: every "<view>.input" key.
std::vector<std::string> fixture_views(const SafeTensorsFile& f) {
  std::vector<std::string> views;
  const std::string suffix = ".input";
  for (const auto& [name, t] : f.tensors)
    if (name.size() > suffix.size() && name.compare(name.size() - suffix.size(), suffix.size(), suffix) == 0)
      views.push_back(name.substr(0, name.size() - suffix.size()));
  return views;
}

std::vector<float> channel(const std::vector<float>& v, size_t ch) {
  return {v.begin() + ch * kPlane, v.begin() + (ch + 1) * kPlane};
}

}  // namespace

TEST(JacquardParity, FixtureHoldsTwoViewsOfTheSharedData) {
  GRASP_SHARED_FILE(golden_path, "golden/jacquard_inputs_targets.safetensors");
  GRASP_SHARED_FILE(root, "data/jacquard");
  const auto golden = read_safetensors(golden_path);
  const JacquardDataset ds(root);
  const auto views = fixture_views(golden);
  ASSERT_EQ(views.size(), 2u);
  for (const auto& v : views) {
    EXPECT_NO_THROW(ds.index_of(v)) << v;
    EXPECT_EQ(golden.at(v + ".input").shape, (std::vector<int64_t>{4, 224, 224})) << v;
    EXPECT_EQ(golden.at(v + ".target").shape, (std::vector<int64_t>{4, 224, 224})) << v;
  }
}

// Depth normalised at 1024 x 1024, then resized by the skimage-equivalent resize: within 1e-4
// of the reference (measured 3.6e-7: float32 rounding of the mean).
TEST(JacquardParity, DepthMatchesGoldenWithin1e4) {
  GRASP_SHARED_FILE(golden_path, "golden/jacquard_inputs_targets.safetensors");
  GRASP_SHARED_FILE(root, "data/jacquard");
  const auto golden = read_safetensors(golden_path);
  const JacquardDataset ds(root);
  for (const auto& view : fixture_views(golden)) {
    const Sample s = make_sample(ds, ds.index_of(view));
    const auto want = golden.at(view + ".input").to_f32();
    ASSERT_EQ(s.input.size(), want.size()) << view;
    const auto a = channel(s.input, 0), b = channel(want, 0);
    const double worst = max_abs_diff(a, b);
    const size_t at = index_of_max_abs_diff(a, b);
    std::printf("%s depth: max |ours - golden| = %.3g\n", view.c_str(), worst);
    EXPECT_LE(worst, 1e-4) << view << " worst at (" << at / kSize << ", " << at % kSize << "): got " << a[at]
                           << ", want " << b[at];
  }
}

namespace {

// The reference's anti-aliasing kernel, as the golden files pin it: the same as ours except that
// exp(-1 / (2 sigma^2)) (the weight at distance 1) is one ulp below the correctly rounded value
// that libm returns (0.85487501672466948; the exact value lies 0.36 ulp below it). That is what a
// faithfully but not correctly rounded exp gives, e.g. numpy's AVX-512 exp (the golden files were
// made on Debian 12, whose libm is the one here). Of the 14 one-ulp changes of a single weight it is
// the only one that reproduces every golden RGB value.
double golden_kernel_exp(double x) {
  const double sigma = (1024.0 / 224.0 - 1) / 2;
  const double at_distance_1 = -0.5 / (sigma * sigma);
  const double e = std::exp(x);
  return x == at_distance_1 ? std::nextafter(e, 0.0) : e;
}

// Channels 1-3 of a sample from a resized uint8 RGB image: /255, minus the scalar mean.
std::vector<float> normalised_rgb(const cv::Mat& rgb) {
  std::vector<float> out(3 * kPlane);
  double sum = 0;
  for (size_t r = 0; r < kSize; ++r)
    for (size_t c = 0; c < kSize; ++c)
      for (size_t k = 0; k < 3; ++k) {
        const float v = static_cast<float>(rgb.at<cv::Vec3b>(int(r), int(c))[k]) / 255.0f;
        out[k * kPlane + r * kSize + c] = v;
        sum += v;
      }
  const float mean = static_cast<float>(sum / (3.0 * kPlane));
  for (float& v : out) v -= mean;
  return out;
}

// Per view: the number of RGB values (of 3 x 224 x 224) that the libm kernel puts one uint8 level
// away from the golden one, as measured. 0_1d78...: 363 pixels (in all three channels, a grey
// object) whose resized value sits on an integer with our kernel and a hair below it with the
// golden one, so the golden astype(uint8) truncates one level lower (e.g. 85 against our 86).
size_t expected_rgb_level_flips(const std::string& view) { return view.rfind("0_1d7830c5", 0) == 0 ? 1089 : 0; }

}  // namespace

// RGB resized (libm kernel) then normalised: equal to the golden values except for the measured
// one-level truncation flips above (1/255 there; the mean moves by < 3e-5 everywhere else).
TEST(JacquardParity, RgbMatchesGoldenUpToMeasuredTruncationFlips) {
  GRASP_SHARED_FILE(golden_path, "golden/jacquard_inputs_targets.safetensors");
  GRASP_SHARED_FILE(root, "data/jacquard");
  const auto golden = read_safetensors(golden_path);
  const JacquardDataset ds(root);
  for (const auto& view : fixture_views(golden)) {
    const Sample s = make_sample(ds, ds.index_of(view));
    const auto want = golden.at(view + ".input").to_f32();
    ASSERT_EQ(s.input.size(), want.size()) << view;
    const std::vector<float> a(s.input.begin() + kPlane, s.input.end()), b(want.begin() + kPlane, want.end());
    size_t flips = 0;
    double rest = 0;
    for (size_t i = 0; i < a.size(); ++i) {
      const double d = std::abs(double(a[i]) - b[i]);
      if (d > 1e-4) ++flips;
      else rest = std::max(rest, d);
    }
    std::printf("%s RGB: %zu values a uint8 level off, max |ours - golden| = %.3g (elsewhere %.3g)\n",
                view.c_str(), flips, max_abs_diff(a, b), rest);
    EXPECT_LE(flips, expected_rgb_level_flips(view)) << view;
    EXPECT_LE(max_abs_diff(a, b), 1 / 255.0 + 1e-4) << view;
    EXPECT_LE(rest, 1e-4) << view;
  }
}

// With the golden kernel the resize reproduces the reference bit for bit: every RGB value.
TEST(JacquardParity, RgbWithTheGoldenKernelMatchesExactly) {
  GRASP_SHARED_FILE(golden_path, "golden/jacquard_inputs_targets.safetensors");
  GRASP_SHARED_FILE(root, "data/jacquard");
  const auto golden = read_safetensors(golden_path);
  const JacquardDataset ds(root);
  const double sigma = reference_antialias_sigma(1024, 224);
  const std::vector<double> kernel = reference_gaussian_kernel(sigma, 4.0, golden_kernel_exp);
  ASSERT_NE(kernel, reference_gaussian_kernel(sigma));  // the two kernels differ (in the last bits)
  for (const auto& view : fixture_views(golden)) {
    const auto images = ds.images(ds.index_of(view));
    ASSERT_EQ(images->rgb.rows, 1024);
    const cv::Mat rgb = resize_reference(images->rgb, {224, 224}, kernel, kernel);
    const auto want = golden.at(view + ".input").to_f32();
    const std::vector<float> b(want.begin() + kPlane, want.end());
    const auto a = normalised_rgb(rgb);
    const double worst = max_abs_diff(a, b);
    std::printf("%s RGB with the golden kernel: max |ours - golden| = %.3g\n", view.c_str(), worst);
    EXPECT_LE(worst, 1e-6) << view;
  }
}

// Targets drawn from the reference's integer GT corners: identical maps (float32 of the same
// doubles; 1e-6 covers a last-bit difference between cos/sin implementations).
TEST(JacquardParity, TargetsEqualGolden) {
  GRASP_SHARED_FILE(golden_path, "golden/jacquard_inputs_targets.safetensors");
  GRASP_SHARED_FILE(root, "data/jacquard");
  const auto golden = read_safetensors(golden_path);
  const JacquardDataset ds(root);
  for (const auto& view : fixture_views(golden)) {
    const Sample s = make_sample(ds, ds.index_of(view));
    const auto want = golden.at(view + ".target").to_f32();
    ASSERT_EQ(s.target.size(), want.size()) << view;
    for (size_t ch = 0; ch < 4; ++ch) {
      const auto a = channel(s.target, ch), b = channel(want, ch);
      size_t differing = 0;
      for (size_t i = 0; i < kPlane; ++i) differing += std::abs(a[i] - b[i]) > 1e-6f;
      const size_t at = index_of_max_abs_diff(a, b);
      std::printf("%s target channel %zu: %zu pixels differ, max |ours - golden| = %.3g\n", view.c_str(), ch,
                  differing, max_abs_diff(a, b));
      EXPECT_EQ(differing, 0u) << view << " channel " << ch << " e.g. at (" << at / kSize << ", " << at % kSize
                               << "): got " << a[at] << ", want " << b[at];
    }
    double pos = 0;
    for (size_t i = 0; i < kPlane; ++i) pos += want[i];
    EXPECT_GT(pos, 100) << view << ": the fixture's grasp regions should not be empty";
  }
}

// The GT the metric sees: grasp-line corners scaled by 224 / 1024, then truncated to integers
// (the reference's rotate/zoom about (112, 112) cast to int, even for the identity transform).
TEST(JacquardParity, GroundTruthCornersAreScaledAndTruncated) {
  GRASP_SHARED_FILE(root, "data/jacquard");
  const JacquardDataset ds(root);
  for (size_t index : {size_t{0}, ds.size() - 1}) {
    const Sample s = make_sample(ds, index);
    const auto& src = ds.rects(index);
    ASSERT_EQ(s.gt.size(), src.size());
    for (size_t k = 0; k < src.size(); ++k)
      for (size_t j = 0; j < 4; ++j) {
        const PointRC p{src[k].pts[j].r * (224.0 / 1024.0), src[k].pts[j].c * (224.0 / 1024.0)};
        ASSERT_EQ(s.gt[k].pts[j].r, std::trunc((p.r - 112) + 112)) << s.id << " rect " << k << " corner " << j;
        ASSERT_EQ(s.gt[k].pts[j].c, std::trunc((p.c - 112) + 112)) << s.id << " rect " << k << " corner " << j;
      }
  }
}
