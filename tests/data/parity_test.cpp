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

// Pixels where some target map differs from the golden by more than 1e-4, counted apart on the
// grasp pixels (golden quality > 0) and the background; `grasp` / `background` get the totals.
struct TargetMismatch {
  size_t grasp = 0, background = 0, grasp_pixels = 0, background_pixels = 0;
};
TargetMismatch target_mismatch(const std::vector<float>& a, const std::vector<float>& want, size_t plane) {
  TargetMismatch m;
  for (size_t i = 0; i < plane; ++i) {
    bool same = true;
    for (size_t k = 0; k < 4; ++k) same = same && std::abs(a[k * plane + i] - want[k * plane + i]) <= 1e-4f;
    const bool grasp = want[i] > 0;
    (grasp ? m.grasp_pixels : m.background_pixels) += 1;
    if (!same) (grasp ? m.grasp : m.background) += 1;
  }
  return m;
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
  // Every target pixel agrees, on the grasps and on the background (measured: 0 mismatches on
  // each; a 99 % agreement would let a third of a grasp region be wrong).
  const TargetMismatch m = target_mismatch(s.target, want_target, plane);
  std::printf("%s: target mismatches %zu of %zu grasp pixels, %zu of %zu background pixels\n", key.c_str(), m.grasp,
              m.grasp_pixels, m.background, m.background_pixels);
  EXPECT_GT(m.grasp_pixels, 500u) << key << ": the golden target has grasp pixels";
  EXPECT_EQ(m.grasp, 0u) << key;
  EXPECT_EQ(m.background, 0u) << key;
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
