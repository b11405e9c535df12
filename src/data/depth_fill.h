// Filling missing (zero or NaN) depth pixels: OpenCV Navier-Stokes inpaint and RGB-guided colorization.
#pragma once
#include <string>

#include <opencv2/core.hpp>

namespace grasp::data {

enum class DepthFiller { kInpaint, kColorization };

DepthFiller parse_depth_filler(const std::string& name);  // "inpaint" | "colorization"
std::string to_string(DepthFiller filler);

// Which quadratic energy the colorization fill minimises over the unknown depths D (known fixed).
//  kLevinRows:  sum over every pixel r of (D(r) - sum_s w_rs D(s))^2 (Levin et al. 2004, eq. 1),
//               w_rs normalised per row; solved through its normal equations (5 x 5 stencil).
//  kLevinUnknownRows: the same sum over the unknown pixels only: its minimum (0) is the square
//               system of Levin's code (each unknown = the weighted mean of its window), solved
//               exactly through the SPD normal equations.
//  kLaplacian:  sum over neighbour pairs of w_rs (D(r) - D(s))^2 with symmetrised weights: its
//               optimum makes every unknown the weighted mean of its neighbours (3 x 3 stencil).
enum class ColorizationEnergy { kLevinRows, kLevinUnknownRows, kLaplacian };

ColorizationEnergy parse_colorization_energy(const std::string& name);  // levin | levin-unknown | laplacian
std::string to_string(ColorizationEnergy energy);

struct ColorizationOptions {
  // w_rs = exp(-(Y(r) - Y(s))^2 / (2 sigma_r^2)), 2 sigma_r^2 = max(variance_scale * var_r,
  // -min_s (Y(r) - Y(s))^2 / ln(0.01), min_variance); var_r is the variance of Y (in [0, 1]) over
  // the window of r. The second term keeps the most similar neighbour's weight >= 0.01.
  double variance_scale = 0.6;
  double min_variance = 1e-4;
  double weight_floor = 1e-4;  // added to every weight: keeps each hole connected to known pixels
  int radius = 1;              // window (2 radius + 1)^2
  ColorizationEnergy energy = ColorizationEnergy::kLaplacian;
};

// Missing pixels of a depth image: not finite, 0 or negative. Returns a CV_8U mask (255 = missing).
cv::Mat missing_depth_mask(const cv::Mat& depth);

// The reference fill: pad 1 px (BORDER_DEFAULT), mask = pixels == 0 (NaN, Inf and negatives count as 0), scale by
// max|img|, cv::inpaint(radius 1, INPAINT_NS), remove the border, scale back. depth: [H, W] CV_32F.
cv::Mat fill_depth_inpaint(const cv::Mat& depth);
// The same fill of the pixels `missing` marks (CV_8U [H, W], 255 = missing) only; every other pixel,
// zeros included, is known and kept exactly.
cv::Mat fill_depth_inpaint(const cv::Mat& depth, const cv::Mat& missing);

// Levin-style RGB-guided fill: known pixels are kept exactly; the unknowns solve a sparse symmetric
// positive definite system with CHOLMOD. depth: [H, W] CV_32F; guide: [H, W] CV_8UC3 BGR or CV_8UC1.
cv::Mat fill_depth_colorization(const cv::Mat& depth, const cv::Mat& guide, const ColorizationOptions& options = {});

// Dispatches on `filler`; `guide` is only used by the colorization fill.
cv::Mat fill_depth(const cv::Mat& depth, const cv::Mat& guide, DepthFiller filler,
                   const ColorizationOptions& options = {});

}  // namespace grasp::data
