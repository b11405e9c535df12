// Tests of the depth fillers (reference inpaint, RGB-guided colorization) and their evaluation.
#include "data/depth_fill.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>

#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "data/depth_fill_eval.h"
#include "support/shared.h"

using namespace grasp::data;

namespace {

// A smooth table-like surface [H, W] metres and a guide that shares its structure.
cv::Mat smooth_depth(int h, int w) {
  cv::Mat d(h, w, CV_32F);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c) d.at<float>(r, c) = 0.7f + 0.0004f * r + 0.03f * std::sin(c / 23.0) * std::cos(r / 31.0);
  return d;
}

cv::Mat guide_from(const cv::Mat& depth) {  // brighter = nearer, CV_8UC3 BGR
  cv::Mat g8;
  cv::normalize(depth, g8, 20, 230, cv::NORM_MINMAX, CV_8U);
  cv::Mat bgr;
  cv::cvtColor(g8, bgr, cv::COLOR_GRAY2BGR);
  return bgr;
}

// Hole pattern: random pixels, a blob, a full border row and column stretch, and NaN pixels.
cv::Mat punch_holes(const cv::Mat& depth, cv::Mat& hidden) {
  hidden = make_eval_holes(cv::Mat(depth.size(), CV_8U, cv::Scalar(255)), 42, {0.08, 3, 3, 9, 0});
  cv::circle(hidden, {depth.cols / 2, depth.rows / 2}, 12, cv::Scalar(255), cv::FILLED);
  hidden.row(0).colRange(3, 40).setTo(255);
  hidden.col(0).rowRange(10, 30).setTo(255);
  hidden.at<uint8_t>(depth.rows - 1, depth.cols - 1) = 255;
  cv::Mat input = depth.clone();
  input.setTo(0.0f, hidden);
  for (int k = 0; k < 20; ++k) {
    input.at<float>(5 + k, 50) = std::numeric_limits<float>::quiet_NaN();
    hidden.at<uint8_t>(5 + k, 50) = 255;
  }
  return input;
}

double constant_fill_rmse_mm(const cv::Mat& truth, const cv::Mat& input, const cv::Mat& hidden) {
  const double mean = cv::mean(truth, hidden == 0)[0];
  cv::Mat filled = input.clone();
  filled.setTo(static_cast<float>(mean), hidden);
  return hidden_rmse_mm(truth, filled, hidden);
}

}  // namespace

TEST(DepthFill, BothFillersFillEveryHoleAndKeepKnownPixelsExactly) {
  const cv::Mat truth = smooth_depth(120, 160);
  cv::Mat hidden;
  const cv::Mat input = punch_holes(truth, hidden);
  ASSERT_GT(cv::countNonZero(missing_depth_mask(input)), 1000);
  for (const DepthFiller filler : {DepthFiller::kInpaint, DepthFiller::kColorization}) {
    const cv::Mat out = fill_depth(input, guide_from(truth), filler);
    ASSERT_EQ(out.type(), CV_32FC1);
    ASSERT_EQ(out.size(), input.size());
    EXPECT_EQ(cv::countNonZero(missing_depth_mask(out)), 0) << to_string(filler);
    int changed_known = 0;
    for (int r = 0; r < out.rows; ++r)
      for (int c = 0; c < out.cols; ++c)
        if (!hidden.at<uint8_t>(r, c)) changed_known += out.at<float>(r, c) != input.at<float>(r, c);
    EXPECT_EQ(changed_known, 0) << to_string(filler);
    // Every fill stays inside the range of the surface (no zeros, no overshoot).
    double lo = 0, hi = 0;
    cv::minMaxLoc(out, &lo, &hi);
    EXPECT_GT(lo, 0.6) << to_string(filler);
    EXPECT_LT(hi, 0.85) << to_string(filler);
  }
}

TEST(DepthFill, ColorizationBeatsAConstantFillOnASmoothSurface) {
  const cv::Mat truth = smooth_depth(120, 160);
  cv::Mat hidden;
  const cv::Mat input = punch_holes(truth, hidden);
  const double constant = constant_fill_rmse_mm(truth, input, hidden);
  for (const auto energy : {ColorizationEnergy::kLaplacian, ColorizationEnergy::kLevinRows,
                            ColorizationEnergy::kLevinUnknownRows}) {
    ColorizationOptions o;
    o.energy = energy;
    const double rmse = hidden_rmse_mm(truth, fill_depth_colorization(input, guide_from(truth), o), hidden);
    EXPECT_LT(rmse, 0.1 * constant) << to_string(energy) << ": " << rmse << " mm vs constant " << constant << " mm";
  }
}

TEST(DepthFill, ColorizationFollowsGuideEdgesAcrossADepthStep) {
  // A can top (0.60 m) on a table (0.70 m); the guide has the same round edge. A blob hides the
  // right half of the can, so the edge's curve is only visible in the guide.
  cv::Mat truth(100, 100, CV_32F, cv::Scalar(0.70f));
  cv::circle(truth, {45, 50}, 20, cv::Scalar(0.60f), cv::FILLED);
  cv::Mat guide(100, 100, CV_8UC3, cv::Scalar(200, 200, 200));
  cv::circle(guide, {45, 50}, 20, cv::Scalar(40, 60, 160), cv::FILLED);
  cv::Mat hidden(truth.size(), CV_8U, cv::Scalar(0));
  cv::circle(hidden, {62, 50}, 18, cv::Scalar(255), cv::FILLED);
  cv::Mat input = truth.clone();
  input.setTo(0.0f, hidden);
  const double color = hidden_rmse_mm(truth, fill_depth_colorization(input, guide), hidden);
  const double inpaint = hidden_rmse_mm(truth, fill_depth_inpaint(input), hidden);
  EXPECT_LT(color, 2.0) << "colorization " << color << " mm";
  std::printf("can edge: colorization %.3f mm, inpaint %.3f mm\n", color, inpaint);
  EXPECT_LT(color, 0.5 * inpaint) << "colorization " << color << " mm, inpaint " << inpaint << " mm";
}

TEST(DepthFill, RejectsBadInputs) {
  const cv::Mat truth = smooth_depth(20, 30);
  cv::Mat holes = truth.clone();
  holes.at<float>(3, 3) = 0;
  EXPECT_THROW(fill_depth_colorization(holes, cv::Mat(10, 10, CV_8UC3)), grasp::Error);
  EXPECT_THROW(fill_depth_colorization(cv::Mat(20, 30, CV_32F, cv::Scalar(0)), guide_from(truth)), grasp::Error);
  EXPECT_THROW(fill_depth_inpaint(cv::Mat(20, 30, CV_32F, cv::Scalar(0))), grasp::Error);
  EXPECT_THROW(fill_depth_inpaint(cv::Mat(20, 30, CV_8U, cv::Scalar(1))), grasp::Error);
  EXPECT_THROW(parse_depth_filler("median"), grasp::Error);
  // Nothing missing: both return the input unchanged.
  EXPECT_EQ(cv::countNonZero(fill_depth_colorization(truth, guide_from(truth)) != truth), 0);
  EXPECT_EQ(cv::countNonZero(fill_depth_inpaint(truth) != truth), 0);
}

TEST(DepthFillEval, HolesAreSeededInsideTheValidInteriorAndScoredInMm) {
  cv::Mat valid(60, 80, CV_8U, cv::Scalar(255));
  valid(cv::Rect(0, 0, 20, 60)).setTo(0);
  const HoleOptions o{0.05, 4, 3, 8, 2};
  const cv::Mat a = make_eval_holes(valid, 5, o), b = make_eval_holes(valid, 5, o), c = make_eval_holes(valid, 6, o);
  EXPECT_EQ(cv::countNonZero(a != b), 0);
  EXPECT_GT(cv::countNonZero(a != c), 0);
  EXPECT_GT(cv::countNonZero(a), 0);
  EXPECT_EQ(cv::countNonZero(a & (valid == 0)), 0);
  EXPECT_EQ(cv::countNonZero(a.row(0)) + cv::countNonZero(a.row(1)) + cv::countNonZero(a.col(79)), 0);
  cv::Mat truth(60, 80, CV_32F, cv::Scalar(1.0f)), filled = truth + 0.003f;
  EXPECT_NEAR(hidden_rmse_mm(truth, filled, a), 3.0, 1e-3);
}

TEST(DepthFillEval, BothFillersScoreFinitelyOnARealCornellImage) {
  GRASP_SHARED_FILE(depth_file, "data/cornell/01/pcd0100d.tiff");
  for (const DepthFiller filler : {DepthFiller::kInpaint, DepthFiller::kColorization}) {
    const FillEvalRow row = evaluate_fill(depth_file, filler, 7);
    EXPECT_EQ(row.id, "pcd0100");
    EXPECT_GT(row.hidden, 10000);
    EXPECT_TRUE(std::isfinite(row.rmse_mm)) << to_string(filler);
    EXPECT_GT(row.rmse_mm, 0.1) << to_string(filler);
    EXPECT_LT(row.rmse_mm, 25.0) << to_string(filler);
  }
}
