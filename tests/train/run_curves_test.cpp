// grasp curves' parts: metrics.csv read back (values, absent cells, bad files) and two runs drawn in one picture.
#include "train/run_curves.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "common/check.h"
#include "support/scratch.h"
#include "train/grasp_objective.h"

using namespace grasp;
using namespace grasp::train;

namespace {
void write(const std::filesystem::path& p, const std::string& text) {
  std::filesystem::create_directories(p.parent_path());
  std::ofstream(p) << text;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// Columns x in [x0, x1) of `img` holding a pixel near colour c anywhere in rows [y0, y1).
int columns_with_colour(const cv::Mat& img, int x0, int x1, int y0, int y1, cv::Vec3b c) {
  int n = 0;
  for (int x = x0; x < x1; ++x)
    for (int y = y0; y < y1; ++y) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      if (std::abs(p[0] - c[0]) + std::abs(p[1] - c[1]) + std::abs(p[2] - c[2]) <= 30) {
        ++n;
        break;
      }
    }
  return n;
}
}  // namespace

TEST(RunCurves, MetricsCsvWrittenByATrainingRunReadsBack) {
  std::vector<EpochMetrics> history(3);
  for (int e = 0; e < 3; ++e) {
    history[e].epoch = e;
    history[e].step = 20 * (e + 1);
    history[e].lr = 1e-3;
    history[e].seconds = 40.5 + e;
    history[e].values = {{"loss", 1.0 / (e + 1)}, {"loss_pos", 0.1}, {"loss_cos", 0.2}, {"loss_sin", 0.3},
                         {"loss_width", 0.4}};
    if (e != 1) history[e].values["val_accuracy"] = 0.25 * e, history[e].values["val_loss"] = 0.5;  // epoch 2: none
  }
  const grasp::testing::Scratch tmp("run_curves_read");
  write(tmp / "run" / "metrics.csv", metrics_csv(grasp_metric_schema(), history));
  const RunMetrics run = read_metrics_csv(tmp / "run");
  EXPECT_EQ(run.label, "run");
  ASSERT_EQ(run.epochs.size(), 3u);
  EXPECT_EQ(run.epochs[2].epoch, 2);
  EXPECT_EQ(run.epochs[2].step, 60);
  EXPECT_NEAR(run.epochs[0].get("loss"), 1.0, 1e-6);
  EXPECT_NEAR(run.epochs[2].get("val_accuracy"), 0.5, 1e-6);
  EXPECT_FALSE(run.epochs[1].has("val_accuracy"));
  EXPECT_NEAR(run.epochs[1].seconds, 41.5, 1e-9);
}

TEST(RunCurves, BadFilesNameTheFileLineAndColumn) {
  const grasp::testing::Scratch tmp("run_curves_bad");
  write(tmp / "a.csv", "epoch,loss\n1,0.5\n2,abc\n");
  EXPECT_NE(error_of([&] { read_metrics_csv(tmp / "a.csv"); }).find("a.csv line 3, column 'loss': expected a number, got 'abc'"),
            std::string::npos)
      << error_of([&] { read_metrics_csv(tmp / "a.csv"); });
  write(tmp / "b.csv", "epoch,loss\n1,0.5,7\n");
  EXPECT_NE(error_of([&] { read_metrics_csv(tmp / "b.csv"); }).find("b.csv line 2: expected 2 cells"), std::string::npos);
  write(tmp / "c.csv", "step,loss\n1,0.5\n");
  EXPECT_NE(error_of([&] { read_metrics_csv(tmp / "c.csv"); }).find("'epoch' column"), std::string::npos);
  EXPECT_NE(error_of([&] { read_metrics_csv(tmp / "missing"); }).find("cannot read"), std::string::npos);
  write(tmp / "d.csv", "epoch,loss\n1,0.5\n");
  const RunMetrics d = read_metrics_csv(tmp / "d.csv", "d");
  EXPECT_NE(error_of([&] { draw_run_comparison({d}, {"val_psnr"}, tmp / "x.png"); }).find("run 'd' has no column 'val_psnr'"),
            std::string::npos);
}

TEST(RunCurves, TwoRunsAreDrawnInTheirOwnColoursInEveryPanel) {
  const grasp::testing::Scratch tmp("run_curves_draw");
  std::string a = "epoch,loss,val_accuracy\n", b = a;
  for (int e = 1; e <= 30; ++e) {
    a += std::to_string(e) + "," + std::to_string(1.0 / e) + ",0.2\n";
    if (e <= 15) b += std::to_string(e) + "," + std::to_string(2.0 / e) + ",0.8\n";  // a shorter run
  }
  write(tmp / "fp32" / "metrics.csv", a);
  write(tmp / "bf16" / "metrics.csv", b);
  const auto png = tmp / "both.png";
  draw_run_comparison({read_metrics_csv(tmp / "fp32"), read_metrics_csv(tmp / "bf16")}, {"loss", "val_accuracy"}, png);
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 900);
  const cv::Vec3b first(180, 90, 20), second(30, 110, 230);
  // Panel areas: x 70..430 and 520..880, y 30..320; the legends sit in the top right 112 x 40 pixels.
  for (int x0 : {70, 520}) {
    EXPECT_GT(columns_with_colour(img, x0 + 5, x0 + 240, 30, 320, first), 150) << x0;
    const int second_columns = columns_with_colour(img, x0 + 5, x0 + 240, 30, 320, second);
    EXPECT_GT(second_columns, 100) << x0;  // 15 of 30 epochs: about half the width
    EXPECT_EQ(columns_with_colour(img, x0 + 200, x0 + 240, 30, 320, second), 0) << x0;  // and no further
  }
  // Accuracy panel fixed to 0..1: 0.2 lies at row 30 + 289 * 0.8, 0.8 at 30 + 289 * 0.2.
  EXPECT_GT(columns_with_colour(img, 600, 700, 30 + 231 - 3, 30 + 231 + 4, first), 90);
  EXPECT_GT(columns_with_colour(img, 560, 640, 30 + 58 - 3, 30 + 58 + 4, second), 70);
}

// The legend goes to the corner that hides the fewest points: an accuracy near 1 keeps the top free.
TEST(RunCurves, TheLegendMovesOffCurvesRunningAlongTheTop) {
  const grasp::testing::Scratch tmp("run_curves_legend");
  std::string a = "epoch,val_accuracy\n";
  for (int e = 1; e <= 30; ++e) a += std::to_string(e) + ",0.95\n";
  write(tmp / "run" / "metrics.csv", a);
  const auto png = tmp / "top.png";
  draw_run_comparison({read_metrics_csv(tmp / "run")}, {"val_accuracy"}, png);
  const cv::Mat img = cv::imread(png.string());
  ASSERT_FALSE(img.empty());
  // 0.95 -> row 30 + 289 * 0.05 = 44, across the panel (x 70..430), right through where a top-right
  // legend (x 318..426, y 34..58) would sit.
  const int row = 30 + 14;
  EXPECT_GT(columns_with_colour(img, 330, 420, row - 2, row + 3, cv::Vec3b(180, 90, 20)), 80);
}
