// scikit-image 0.19 resize(preserve_range=True) with its defaults, reproduced for the Jacquard path.
#pragma once
#include <vector>

#include <opencv2/core.hpp>

namespace grasp::data {

// The 1-D kernel of scipy.ndimage.gaussian_filter1d(sigma, truncate): radius int(truncate * sigma
// + 0.5), weights exp(-0.5 / sigma^2 * x^2) for x = -radius..radius divided by their sum (numpy's
// pairwise order). Returned from the centre outwards: w[0] for x = 0, w[k] for x = ±k. Empty when
// sigma <= 1e-15 (scipy skips that axis), {1} when the radius is 0. `exp_fn` replaces std::exp
// (libm, correctly rounded for the Jacquard kernel); numpy's vectorised exp can differ from it in
// the last bit, see tests/data/jacquard_parity_test.cpp.
std::vector<double> reference_gaussian_kernel(double sigma, double truncate = 4.0, double (*exp_fn)(double) = nullptr);

// skimage's anti-aliasing sigma for one axis: max(0, (in / out - 1) / 2); 0 when enlarging.
double reference_antialias_sigma(int in, int out);

// skimage.transform.resize(img, size, preserve_range=True) with its defaults (order 1, mode
// 'reflect', clip=True, anti-aliasing on when shrinking), then .astype(img.dtype) as the
// reference's Image.resize does:
//  1. the image as float: uint8 -> float64, float32 stays float32;
//  2. a Gaussian pre-filter per axis, rows (axis 0) first, with reference_gaussian_kernel(
//     reference_antialias_sigma(in, out)) (scipy gaussian_filter, mode 'mirror' = numpy/skimage
//     'reflect' = OpenCV BORDER_REFLECT_101: d c b | a b c d | c b a), each pass rounded to the
//     working float type; never across channels;
//  3. scipy.ndimage.zoom(order 1, grid_mode=True, mode 'mirror'): output pixel k samples input
//     coordinate (k + 0.5) * in / out - 0.5 per axis, bilinear, in float64, rounded to the working type;
//  4. clipped to the input's value range, cast back: uint8 truncated, float32 unchanged.
// Every operation is done in scipy's order without fused multiply-adds, so the result is the
// reference's to the bit for the same kernel. CV_8UC1/3 or CV_32FC1/3; the same size returns a copy.
cv::Mat resize_reference(const cv::Mat& img, cv::Size size);

// The same with the anti-aliasing kernels given (as reference_gaussian_kernel returns them; empty:
// that axis is not filtered).
cv::Mat resize_reference(const cv::Mat& img, cv::Size size, const std::vector<double>& row_kernel,
                         const std::vector<double>& col_kernel);

}  // namespace grasp::data
