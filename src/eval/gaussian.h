// Separable Gaussian blur with the semantics of skimage.filters.gaussian / scipy gaussian_filter.
#pragma once
#include <vector>

#include "eval/map.h"

namespace grasp::eval {

// Normalised 1-D kernel [2 * radius + 1], radius = int(truncate * sigma + 0.5), weights
// exp(-x^2 / (2 sigma^2)) / sum (double), as scipy.ndimage's _gaussian_kernel1d.
std::vector<double> gaussian_kernel(double sigma, double truncate = 4.0);

// Gaussian filter of a float32 map, boundary mode "nearest" (edge pixels repeated), kernel
// truncated at `truncate` sigma. Like scipy.ndimage.gaussian_filter on a float32 array (which
// skimage.filters.gaussian(preserve_range=True) calls): one 1-D pass per axis, rows axis (0)
// first, each output sample summed in double and stored as float32 between passes. sigma <= 1e-15
// leaves the map unchanged (scipy skips such axes).
Map gaussian_filter(const Map& image, double sigma, double truncate = 4.0);

}  // namespace grasp::eval
