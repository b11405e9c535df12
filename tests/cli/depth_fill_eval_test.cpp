// `grasp depth-fill-eval` on small synthetic depth ramps: hidden-pixel counts, RMSE and the
// aggregate rows, checked against the options and the per-image JSON.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <string>

#include "support/cli_run.h"

namespace fs = std::filesystem;
using namespace grasp::testing;

namespace {

constexpr int kRows = 90, kCols = 120;

// pcdNNNNd.tiff (a plane rising `slope_mm` per column from 0.5 m) and a grey pcdNNNNr.png beside it.
void write_ramp(const fs::path& dir, const std::string& id, double slope_mm) {
  fs::create_directories(dir);
  cv::Mat depth(kRows, kCols, CV_32F);
  for (int r = 0; r < kRows; ++r)
    for (int c = 0; c < kCols; ++c) depth.at<float>(r, c) = float(0.5 + 0.001 * slope_mm * c);
  ASSERT_TRUE(cv::imwrite((dir / (id + "d.tiff")).string(), depth));
  ASSERT_TRUE(cv::imwrite((dir / (id + "r.png")).string(), cv::Mat(kRows, kCols, CV_8UC3, cv::Scalar(90, 120, 150))));
}

}  // namespace

// Only random holes (no blobs), 10 % of the pixels at least `border` from the edge: per image a
// Binomial(N, 0.1) count, N = (rows - 4) (cols - 4), within 5 standard deviations. A smooth ramp is
// filled to well within its slope per pixel (an empty fill would be off by the whole 0.5 m); the
// slopes differ so that the mean and the pooled RMSE differ too.
TEST(DepthFillEvalCli, HidesTheRequestedFractionAndFillsRampsClosely) {
  const Scratch s("depth_fill_eval");
  const fs::path data = s / "cornell";
  const double slopes_mm[] = {1, 4, 16};
  const char* ids[] = {"pcd0100", "pcd0101", "pcd0200"};  // sorted by path
  write_ramp(data / "01", ids[0], slopes_mm[0]);
  write_ramp(data / "01", ids[1], slopes_mm[1]);
  write_ramp(data / "02", ids[2], slopes_mm[2]);
  const fs::path json = s / "report.json";
  const CliRun r = run_grasp(s, "depth-fill-eval --data " + data.string() +
                                    " --fillers inpaint colorization --random-fraction 0.1 --blobs 0 --json " +
                                    json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["images"], 3);
  const double n = double(kRows - 4) * (kCols - 4), p = 0.1;
  for (const std::string filler : {"inpaint", "colorization"}) {
    ASSERT_TRUE(j["fillers"].contains(filler)) << j.dump();
    const auto& f = j["fillers"][filler];
    const auto& rows = f["per_image"];
    ASSERT_EQ(rows.size(), 3u) << filler;
    double sum_rmse = 0, sum_sq = 0, hidden = 0, seconds = 0;
    for (size_t k = 0; k < 3; ++k) {
      EXPECT_EQ(rows[k]["id"], ids[k]) << filler;
      const double h = rows[k]["hidden"], e = rows[k]["rmse_mm"];
      EXPECT_NEAR(h, n * p, 5 * std::sqrt(n * p * (1 - p))) << filler << " " << ids[k];
      EXPECT_LT(e, slopes_mm[k]) << filler << " " << ids[k];
      sum_rmse += e, sum_sq += e * e * h, hidden += h, seconds += rows[k]["seconds"].get<double>();
    }
    // The aggregates: mean of the per-image RMSEs, RMSE pooled over every hidden pixel, mean time.
    EXPECT_NEAR(f["rmse_mm_mean"].get<double>(), sum_rmse / 3, 1e-9) << filler;
    EXPECT_NEAR(f["rmse_mm_pooled"].get<double>(), std::sqrt(sum_sq / hidden), 1e-9) << filler;
    EXPECT_NEAR(f["seconds_per_image"].get<double>(), seconds / 3, 1e-9) << filler;
    char row[160];
    std::snprintf(row, sizeof row, "| %s | 3 | %.3f | %.3f | %.0f |", filler.c_str(), sum_rmse / 3,
                  std::sqrt(sum_sq / hidden), hidden / 3);
    EXPECT_NE(r.out.find(row), std::string::npos) << row << " not in\n" << r.out;
  }
}

TEST(DepthFillEvalCli, SkipAndNSelectSortedImages) {
  const Scratch s("depth_fill_eval_select");
  const fs::path data = s / "cornell";
  for (const char* id : {"pcd0100", "pcd0101", "pcd0102"}) write_ramp(data / "01", id, 1.0);
  const fs::path json = s / "report.json";
  const CliRun r = run_grasp(s, "depth-fill-eval --data " + data.string() + " --fillers inpaint --skip 1 --n 1 --json " +
                                    json.string());
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(slurp(json));
  EXPECT_EQ(j["images"], 1);
  ASSERT_EQ(j["fillers"]["inpaint"]["per_image"].size(), 1u);
  EXPECT_EQ(j["fillers"]["inpaint"]["per_image"][0]["id"], "pcd0101");
  EXPECT_FALSE(j["fillers"].contains("colorization"));
  EXPECT_NE(r.out.find("(pcd0101d.tiff .. pcd0101d.tiff)"), std::string::npos) << r.out;
}

TEST(DepthFillEvalCli, FolderWithoutDepthImagesIsAnError) {
  const Scratch s("depth_fill_eval_empty");
  fs::create_directories(s / "empty");
  const CliRun r = run_grasp(s, "depth-fill-eval --data " + (s / "empty").string());
  EXPECT_EQ(r.code, 2);  // bad input
  EXPECT_NE(r.err.find("no pcd*d.tiff files"), std::string::npos) << r.err;
}
