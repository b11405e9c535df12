// Local-maximum peak search with skimage.feature.peak_local_max semantics.
#pragma once
#include <vector>

#include "eval/map.h"

namespace grasp::eval {

struct PeakOptions {
  int min_distance = 20;       // window 2*d+1, border width d, minimum spacing d
  double threshold_abs = 0.2;  // strict: value > threshold (compared in float32, as numpy does)
  int num_peaks = 1;           // at most this many peaks (top-k); <= 0 means no limit
  bool exclude_border = true;  // drop peaks within min_distance pixels of the border
};

struct Peak {
  int r = 0;
  int c = 0;
  float value = 0;
};

// Maximum over the (2*radius+1)^2 window around each pixel, out-of-image samples counting as 0
// (scipy maximum_filter, mode "constant", cval 0).
Map maximum_filter(const Map& image, int radius);

// Peaks strongest first, as skimage peak_local_max(image, min_distance, threshold_abs,
// num_peaks, exclude_border):
//  1. candidates: pixels equal to maximum_filter(image, d) (constant-0 padding); an image where
//     every pixel equals its local maximum (e.g. constant) has no peaks at all;
//  2. keep value > threshold_abs (strict), drop rows/cols < d or >= size - d when exclude_border;
//  3. stable sort by value, highest first, so equal values keep raster order (row, then column);
//  4. greedy spacing: walk that order, drop a candidate whose Chebyshev distance to an accepted
//     peak is < d; stop after num_peaks.
// Plateaus: every pixel of a flat top equals its local max, so the first one in raster order
// (smallest row, then smallest column) is the peak and the rest of the plateau within d is dropped.
// Padding mode only matters with exclude_border = false (newer skimage pads with "nearest").
std::vector<Peak> peak_local_max(const Map& image, const PeakOptions& opts = {});

}  // namespace grasp::eval
