// Hole generation, hidden-pixel RMSE and the per-image evaluation of the depth fillers.
#include "data/depth_fill_eval.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "common/image_header.h"
#include "data/pcd_depth.h"
#include "data/synth_random.h"

namespace grasp::data {

cv::Mat make_eval_holes(const cv::Mat& valid, uint64_t seed, const HoleOptions& o) {
  GRASP_CHECK(valid.type() == CV_8UC1, "make_eval_holes: expected a CV_8UC1 valid mask, got type ", valid.type());
  GRASP_CHECK(o.min_radius >= 1 && o.max_radius >= o.min_radius, "make_eval_holes: expected 1 <= min_radius <= max_radius, got ",
              o.min_radius, ", ", o.max_radius);
  Rng rng(seed);
  cv::Mat hidden(valid.size(), CV_8U, cv::Scalar(0));  // [H, W]
  for (int r = 0; r < valid.rows; ++r)
    for (int c = 0; c < valid.cols; ++c)
      if (rng.bernoulli(o.random_fraction)) hidden.at<uint8_t>(r, c) = 255;
  for (int b = 0; b < o.blobs; ++b) {
    const cv::Point centre(rng.uniform_int(0, valid.cols - 1), rng.uniform_int(0, valid.rows - 1));
    const cv::Size axes(rng.uniform_int(o.min_radius, o.max_radius), rng.uniform_int(o.min_radius, o.max_radius));
    const double angle = rng.uniform(0.0, 180.0);
    cv::ellipse(hidden, centre, axes, angle, 0, 360, cv::Scalar(255), cv::FILLED);
  }
  hidden.setTo(0, valid == 0);
  if (o.border > 0) {
    cv::Mat inner(hidden.size(), CV_8U, cv::Scalar(0));
    const cv::Rect keep(o.border, o.border, hidden.cols - 2 * o.border, hidden.rows - 2 * o.border);
    if (keep.width > 0 && keep.height > 0) hidden(keep).copyTo(inner(keep));
    hidden = inner;
  }
  return hidden;
}

double hidden_rmse_mm(const cv::Mat& truth, const cv::Mat& filled, const cv::Mat& hidden) {
  GRASP_CHECK(truth.size() == filled.size() && truth.size() == hidden.size() && truth.type() == CV_32FC1 &&
                  filled.type() == CV_32FC1,
              "hidden_rmse_mm: expected same-size CV_32FC1 truth/filled and a CV_8UC1 mask");
  double sum = 0;
  long count = 0;
  for (int r = 0; r < truth.rows; ++r)
    for (int c = 0; c < truth.cols; ++c) {
      if (!hidden.at<uint8_t>(r, c)) continue;
      const double t = truth.at<float>(r, c), f = filled.at<float>(r, c);
      const double e = (std::isfinite(f) && f != 0.0) ? f - t : t;
      sum += e * e;
      ++count;
    }
  GRASP_CHECK(count > 0, "hidden_rmse_mm: no hidden pixels");
  return std::sqrt(sum / count) * 1000.0;
}

std::vector<std::filesystem::path> find_depth_files(const std::filesystem::path& dir) {
  namespace fs = std::filesystem;
  GRASP_CHECK(fs::is_directory(dir), "find_depth_files: expected a directory, got ", dir.string());
  auto is_depth = [](const fs::path& p) {
    const std::string name = p.filename().string();
    return name.rfind("pcd", 0) == 0 && name.ends_with("d.tiff");
  };
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    if (e.is_regular_file() && is_depth(e.path())) files.push_back(e.path());
    if (e.is_directory())
      for (const auto& s : fs::directory_iterator(e.path()))
        if (s.is_regular_file() && is_depth(s.path())) files.push_back(s.path());
  }
  std::sort(files.begin(), files.end());
  return files;
}

FillEvalRow evaluate_fill(const std::filesystem::path& depth_file, DepthFiller filler, uint64_t seed,
                          const HoleOptions& holes, const ColorizationOptions& options) {
  const std::string stem = depth_file.stem().string();  // pcdNNNNd
  const std::string id = stem.substr(0, stem.size() - 1);
  check_image_size_before_decoding(depth_file);
  const cv::Mat truth = cv::imread(depth_file.string(), cv::IMREAD_UNCHANGED);  // [H, W] metres
  GRASP_CHECK(!truth.empty() && truth.type() == CV_32FC1, depth_file.string(),
              ": expected a float32 single-channel depth TIFF, got ", truth.empty() ? "an unreadable file" : "another type");
  const std::filesystem::path rgb_file = depth_file.parent_path() / (id + "r.png");
  check_image_size_before_decoding(rgb_file);
  const cv::Mat rgb = cv::imread(rgb_file.string(), cv::IMREAD_COLOR);  // [H, W, 3] BGR
  GRASP_CHECK(!rgb.empty(), rgb_file.string(), ": expected the RGB image beside the depth image, cannot read it");

  const cv::Mat valid = missing_depth_mask(truth) == 0;
  const cv::Mat hidden = make_eval_holes(valid, derive_seed(seed, stable_hash(id.c_str())), holes);
  cv::Mat input = truth.clone();
  input.setTo(0.0f, hidden);
  const auto t0 = std::chrono::steady_clock::now();
  const cv::Mat filled = fill_depth(input, rgb, filler, options);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return {id, cv::countNonZero(hidden), hidden_rmse_mm(truth, filled, hidden), seconds};
}

}  // namespace grasp::data
