// Scoring depth fillers on real depth images: hide valid pixels on purpose, fill, RMSE on them.
#pragma once
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "data/depth_fill.h"

namespace grasp::data {

struct HoleOptions {
  double random_fraction = 0.05;  // each valid pixel hidden with this probability
  int blobs = 8;                  // plus this many filled ellipses ...
  int min_radius = 4;             // ... with semi-axes in [min_radius, max_radius] px
  int max_radius = 20;
  // Pixels closer than this to the image border are never hidden: in the Cornell depth images the
  // first column and a few first-row pixels are artefacts of the reference fill, not measurements.
  int border = 2;
};

// Hidden pixels (CV_8U, 255 = hidden), a subset of `valid` (CV_8U, nonzero = valid); seeded.
cv::Mat make_eval_holes(const cv::Mat& valid, uint64_t seed, const HoleOptions& options = {});

// RMSE in millimetres of `filled` against `truth` (metres) over the `hidden` pixels; NaN or an
// unfilled (0) pixel counts as an error of the whole truth value.
double hidden_rmse_mm(const cv::Mat& truth, const cv::Mat& filled, const cv::Mat& hidden);

struct FillEvalRow {
  std::string id;     // e.g. "pcd0100"
  int hidden = 0;     // hidden pixels
  double rmse_mm = 0;
  double seconds = 0;  // wall time of the fill call
};

// The depth images pcdNNNNd.tiff (with pcdNNNNr.png beside) in `dir` or its sub-folders, sorted.
std::vector<std::filesystem::path> find_depth_files(const std::filesystem::path& dir);

// Hides pixels of one image (seed derived from `seed` and the image id), fills with `filler`, scores.
FillEvalRow evaluate_fill(const std::filesystem::path& depth_file, DepthFiller filler, uint64_t seed,
                          const HoleOptions& holes = {}, const ColorizationOptions& options = {});

}  // namespace grasp::data
