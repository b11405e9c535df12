// Preprocessing parity with the reference pipeline's golden inputs and targets (Cornell pcd0100/0101).
#include <gtest/gtest.h>

#include <cmath>

#include "common/safetensors.h"
#include "data/cornell.h"
#include "data/sample.h"
#include "support/compare.h"
#include "support/shared.h"

using namespace grasp;
using namespace grasp::data;
using grasp::testing::index_of_max_abs_diff;
using grasp::testing::max_abs_diff;

namespace {

// Fraction of pixels where all four target maps agree within 1e-4.
double target_agreement(const std::vector<float>& a, const std::vector<float>& b, size_t plane) {
  size_t agree = 0;
  for (size_t i = 0; i < plane; ++i) {
    bool same = true;
    for (size_t k = 0; k < 4; ++k) same = same && std::abs(a[k * plane + i] - b[k * plane + i]) < 1e-4f;
    agree += same;
  }
  return static_cast<double>(agree) / plane;
}

void expect_parity(const CornellDataset& ds, const SafeTensorsFile& golden, const std::string& key, const std::string& id,
                   const SampleTransform& t) {
  const Sample s = make_sample(ds, ds.index_of(id), t);
  const auto want_input = golden.at(key + ".input").to_f32();
  const auto want_target = golden.at(key + ".target").to_f32();
  ASSERT_EQ(s.input.size(), want_input.size());
  ASSERT_EQ(s.target.size(), want_target.size());
  const size_t plane = 224 * 224;
  for (int ch = 0; ch < 4; ++ch) {
    const std::vector<float> a(s.input.begin() + ch * plane, s.input.begin() + (ch + 1) * plane);
    const std::vector<float> b(want_input.begin() + ch * plane, want_input.begin() + (ch + 1) * plane);
    const double worst = max_abs_diff(a, b);
    const size_t at = index_of_max_abs_diff(a, b);
    std::printf("%s channel %d: max |input - golden| = %.3g\n", key.c_str(), ch, worst);
    EXPECT_LE(worst, 1e-3) << key << " channel " << ch << " worst at (" << at / 224 << ", " << at % 224
                           << "): got " << a[at] << ", want " << b[at];
  }
  const double agreement = target_agreement(s.target, want_target, plane);
  EXPECT_GE(agreement, 0.99) << key;
  std::printf("%s: target agreement %.5f\n", key.c_str(), agreement);
}

}  // namespace

TEST(Parity, PlainCropsMatchGoldenInputsAndTargets) {
  GRASP_SHARED_FILE(golden_path, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(cornell, "data/cornell");
  const CornellDataset ds(cornell);
  const auto golden = read_safetensors(golden_path);
  expect_parity(ds, golden, "pcd0100", "pcd0100", {});
  expect_parity(ds, golden, "pcd0101", "pcd0101", {});
}

TEST(Parity, Rotated90Zoomed075MatchesGolden) {
  GRASP_SHARED_FILE(golden_path, "golden/cornell_inputs_targets.safetensors");
  GRASP_SHARED_FILE(cornell, "data/cornell");
  const CornellDataset ds(cornell);
  const auto golden = read_safetensors(golden_path);
  SampleTransform t;
  t.rotation = M_PI / 2;
  t.zoom = 0.75;
  expect_parity(ds, golden, "pcd0100_rot90_zoom0.75", "pcd0100", t);
}
