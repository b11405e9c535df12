// curves.png: each series lands where its values say, with the best epoch marked.
#include "train/curves.h"
#include "train/grasp_objective.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "support/scratch.h"

using namespace grasp::train;

namespace {

// Pixels of row `y` within [x0, x1) whose BGR colour is within `tol` of `c`.
int pixels_of_colour(const cv::Mat& img, int y, int x0, int x1, cv::Vec3b c, int tol = 40) {
  int n = 0;
  for (int x = x0; x < x1; ++x) {
    const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
    n += std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) <= tol;
  }
  return n;
}

}  // namespace

TEST(Curves, SeriesAreDrawnAtTheirValuesAndTheBestEpochIsMarked) {
  std::vector<EpochMetrics> history(20);
  for (int e = 0; e < 20; ++e) {
    EpochMetrics& m = history[e];
    m.epoch = e;
    const double loss = 1.0 * std::pow(0.8, e);  // falls over a decade and a half on the log axis
    m.values = {{"loss", loss},          {"loss_pos", loss / 4}, {"loss_cos", loss / 4},
                {"loss_sin", loss / 4},  {"loss_width", loss / 4},
                {"val_accuracy", 0.5},  // a flat line half-way up the accuracy panel
                {"val_loss", 0.5}};
  }
  grasp::testing::Scratch tmp("curves");
  const auto png = tmp.dir / "curves.png";
  draw_curves(grasp_metric_schema(), history, png, 9);
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 900);
  EXPECT_EQ(img.rows, 375);

  // Accuracy panel: area x 520..880, y 30..320 (290 rows); 0.5 -> row 30 + 289 - 144.5.
  const cv::Vec3b acc_colour(30, 120, 220);
  const int mid = 30 + 289 - 145;
  int on_line = 0;
  for (int y = mid - 2; y <= mid + 2; ++y) on_line = std::max(on_line, pixels_of_colour(img, y, 520, 880, acc_colour));
  EXPECT_GT(on_line, 200) << "the flat accuracy line is not at 0.5";
  EXPECT_EQ(pixels_of_colour(img, 30 + 289 - 30, 520, 760, acc_colour), 0) << "accuracy colour off its line";

  // Loss panel (x 70..430, y 30..320), log axis from the smallest value (the last epoch's terms,
  // loss / 4) to the largest (the first total, 1): the total at epochs 1, 10 and 20 where log10 puts it.
  const cv::Vec3b total_colour(40, 40, 40);
  const double lo = std::log10(history.back().get("loss") / 4), hi = 0.0;
  for (int epoch : {1, 10, 20}) {
    const double v = std::log10(history[epoch - 1].get("loss"));
    const int xx = 70 + static_cast<int>(std::lround(epoch / 20.0 * 359));
    const int expected = 30 + 289 - static_cast<int>(std::lround((v - lo) / (hi - lo) * 289));
    int found = -1;
    for (int y = std::max(expected - 4, 30); y <= std::min(expected + 4, 319) && found < 0; ++y)
      if (pixels_of_colour(img, y, xx - 1, xx + 2, total_colour, 30) > 0) found = y;
    EXPECT_GE(found, 0) << "no total-loss line near row " << expected << " at epoch " << epoch;
  }

  // The best epoch (0-based 9, so 10 of 20) is a dashed grey line half-way across each panel.
  for (int x0 : {70, 520}) {
    const int xx = x0 + static_cast<int>(std::lround(10.0 / 20.0 * 359));
    int grey = 0;
    for (int y = 40; y < 300; ++y) grey += pixels_of_colour(img.col(xx).t(), 0, y, y + 1, cv::Vec3b(80, 80, 80), 20);
    EXPECT_GT(grey, 80) << "no best-epoch line at x " << xx;
    EXPECT_LT(grey, 220) << "the best-epoch line should be dashed";
  }
}
