// Image resampling with scikit-image's conventions (pixel centres at integer coordinates,
// bilinear interpolation, 'symmetric' = half-sample mirror boundary), so crops match the reference.
#pragma once
#include <array>

#include <opencv2/core.hpp>

namespace grasp::data {

// Inverse map from output (x = col, y = row) to input coordinates:
// x_in = m[0] x + m[1] y + m[2], y_in = m[3] x + m[4] y + m[5].
struct InverseAffine {
  std::array<double, 6> m{1, 0, 0, 0, 1, 0};
};

// The inverse map of skimage.transform.rotate(image, angle_deg, center=(cx, cy)): the composition
// T(c) R(angle) T(-c), built in float64 in the same order as skimage so the rounding matches.
InverseAffine skimage_rotation(double angle_deg, double cx, double cy);

// Warps `src` (CV_8UC1/3 or CV_32FC1/3, any size) by `map` into an image of `out_size`, with
// bilinear interpolation (order 1) and the symmetric boundary, computed in float64. Output pixel
// (r, c) evaluates the map at (x, y) = (c + offset.x, r + offset.y): the crop at `offset` of the
// full warped image, with the same rounding as warping everything and cropping afterwards.
// The result has the type of `src`: uint8 values truncated (numpy astype(uint8)), float32 rounded.
cv::Mat warp_bilinear_symmetric(const cv::Mat& src, const InverseAffine& map, cv::Size out_size,
                                cv::Point offset = {0, 0});

// The reference zoom: removes sr = int(H (1 - f)) / 2 rows and sc = int(W (1 - f)) / 2 columns on
// each side and resizes the centre back to H x W (bilinear, pixel-centre aligned; uint8 results
// truncated). factor in (0, 1]; 1 returns the image unchanged.
cv::Mat zoom_center(const cv::Mat& img, double factor);

// Rows/columns the reference zoom removes on each side: int(extent * (1 - factor)) / 2.
int zoom_margin(int extent, double factor);

// Resizes to `size` with pixel-centre alignment: bilinear when enlarging (== skimage resize order 1),
// area averaging when shrinking (anti-aliased). uint8 results are truncated like the reference.
cv::Mat resize_to(const cv::Mat& img, cv::Size size);

}  // namespace grasp::data
