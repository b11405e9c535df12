// Separable Gaussian blur (mode "nearest", truncate 4 sigma), matching scipy's float32 path.
#include "eval/gaussian.h"

#include <algorithm>
#include <cmath>

namespace grasp::eval {

std::vector<double> gaussian_kernel(double sigma, double truncate) {
  GRASP_CHECK(sigma > 0 && std::isfinite(sigma), "gaussian_kernel: expected sigma > 0, got ", sigma);
  GRASP_CHECK(truncate >= 0, "gaussian_kernel: expected truncate >= 0, got ", truncate);
  const int radius = static_cast<int>(truncate * sigma + 0.5);
  const double exponent_scale = -0.5 / (sigma * sigma);
  std::vector<double> w(size_t(2 * radius + 1));
  double sum = 0;
  for (int x = -radius; x <= radius; ++x) {
    w[size_t(x + radius)] = std::exp(exponent_scale * double(x) * double(x));
    sum += w[size_t(x + radius)];
  }
  for (double& v : w) v /= sum;
  return w;
}

namespace {

// One 1-D correlation with a symmetric kernel along a line of `n` samples spaced `stride` apart,
// edge samples repeated ("nearest"). Sums as scipy's symmetric branch: centre first, then the
// pairs from the outermost inwards, in double.
void filter_line(const float* in, float* out, int n, size_t stride, const std::vector<double>& kernel,
                 std::vector<double>& padded) {
  const int radius = static_cast<int>(kernel.size() / 2);
  padded.resize(size_t(n + 2 * radius));
  for (int i = -radius; i < n + radius; ++i) padded[size_t(i + radius)] = in[size_t(std::clamp(i, 0, n - 1)) * stride];
  const double* centre_w = kernel.data() + radius;
  for (int i = 0; i < n; ++i) {
    const double* x = padded.data() + radius + i;
    double acc = x[0] * centre_w[0];
    for (int j = radius; j >= 1; --j) acc += (x[-j] + x[j]) * centre_w[j];
    out[size_t(i) * stride] = static_cast<float>(acc);
  }
}

}  // namespace

Map gaussian_filter(const Map& image, double sigma, double truncate) {
  GRASP_CHECK(sigma >= 0 && std::isfinite(sigma), "gaussian_filter: expected sigma >= 0, got ", sigma);
  if (sigma <= 1e-15 || image.empty()) return image;
  const std::vector<double> kernel = gaussian_kernel(sigma, truncate);
  std::vector<double> padded;
  Map along_rows(image.rows, image.cols);  // pass 1: axis 0 (down each column)
  for (int c = 0; c < image.cols; ++c)
    filter_line(image.data.data() + c, along_rows.data.data() + c, image.rows, size_t(image.cols), kernel, padded);
  Map out(image.rows, image.cols);  // pass 2: axis 1 (along each row)
  for (int r = 0; r < image.rows; ++r)
    filter_line(along_rows.data.data() + size_t(r) * image.cols, out.data.data() + size_t(r) * image.cols, image.cols, 1,
                kernel, padded);
  return out;
}

}  // namespace grasp::eval
