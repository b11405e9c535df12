// Float64 bilinear warps and resizes with skimage/scipy.ndimage coordinate conventions.
#include "data/resample.h"

#include <cmath>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "common/check.h"

namespace grasp::data {
namespace {

using Mat3 = std::array<std::array<double, 3>, 3>;

Mat3 matmul(const Mat3& a, const Mat3& b) {
  Mat3 out{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
  return out;
}

// Half-sample symmetric index (skimage 'symmetric', numpy.pad 'symmetric', OpenCV BORDER_REFLECT).
inline long mirror_index(long i, long n) {
  if (i >= 0 && i < n) return i;
  const long period = 2 * n;
  long m = i % period;
  if (m < 0) m += period;
  return m < n ? m : period - 1 - m;
}

void check_supported(const cv::Mat& src, const char* op) {
  GRASP_CHECK(src.type() == CV_8UC1 || src.type() == CV_8UC3 || src.type() == CV_32FC1 || src.type() == CV_32FC3, op,
              ": expected a CV_8UC1/3 or CV_32FC1/3 image, got OpenCV type ", src.type());
  GRASP_CHECK(!src.empty(), op, ": expected a non-empty image, got ", src.rows, " x ", src.cols);
}

template <typename T>
inline void store(T* dst, double v) {
  if constexpr (std::is_same_v<T, uint8_t>) {
    // numpy astype(uint8) of values in [0, 255]: truncation toward zero.
    *dst = static_cast<uint8_t>(v < 0 ? 0 : (v > 255 ? 255 : v));
  } else {
    *dst = static_cast<float>(v);
  }
}

// skimage bilinear_interpolation at (r, c): neighbours floor/ceil of the coordinate (equal when it
// is an integer), symmetric boundary; the same weights for every channel.
template <typename T>
inline void bilinear(const cv::Mat& src, double r, double c, T* out) {
  const int channels = src.channels();
  const long rows = src.rows, cols = src.cols;
  const long minr = static_cast<long>(std::floor(r)), minc = static_cast<long>(std::floor(c));
  const long maxr = static_cast<long>(std::ceil(r)), maxc = static_cast<long>(std::ceil(c));
  const double dr = r - minr, dc = c - minc;
  const T* row0 = src.ptr<T>(static_cast<int>(mirror_index(minr, rows)));
  const T* row1 = src.ptr<T>(static_cast<int>(mirror_index(maxr, rows)));
  const long c0 = mirror_index(minc, cols) * channels, c1 = mirror_index(maxc, cols) * channels;
  for (int ch = 0; ch < channels; ++ch) {
    const double top = (1 - dc) * static_cast<double>(row0[c0 + ch]) + dc * static_cast<double>(row0[c1 + ch]);
    const double bottom = (1 - dc) * static_cast<double>(row1[c0 + ch]) + dc * static_cast<double>(row1[c1 + ch]);
    store<T>(out + ch, (1 - dr) * top + dr * bottom);
  }
}

template <typename T>
cv::Mat warp_impl(const cv::Mat& src, const InverseAffine& map, cv::Size out_size, cv::Point offset) {
  const int channels = src.channels();
  cv::Mat dst(out_size, src.type());
  const auto& m = map.m;
  for (int r = 0; r < out_size.height; ++r) {
    const double y = r + offset.y;
    T* out = dst.ptr<T>(r);
    for (int c = 0; c < out_size.width; ++c) {
      const double x = c + offset.x;
      const double xi = m[0] * x + m[1] * y + m[2];
      const double yi = m[3] * x + m[4] * y + m[5];
      bilinear<T>(src, yi, xi, out + c * channels);
    }
  }
  return dst;
}

// scipy.ndimage.zoom(grid_mode=True) coordinates: (k + 0.5) * (in / out) - 0.5, per axis.
std::vector<double> zoom_coordinates(int in, int out) {
  const double zoom = static_cast<double>(in) / static_cast<double>(out);
  std::vector<double> cc(out);
  for (int k = 0; k < out; ++k) {
    double v = static_cast<double>(k);
    v += 0.5;
    v *= zoom;
    v -= 0.5;
    cc[k] = v;
  }
  return cc;
}

template <typename T>
cv::Mat resize_linear_impl(const cv::Mat& src, cv::Size size) {
  const int channels = src.channels();
  const auto rows = zoom_coordinates(src.rows, size.height);
  const auto cols = zoom_coordinates(src.cols, size.width);
  cv::Mat dst(size, src.type());
  for (int y = 0; y < size.height; ++y) {
    T* out = dst.ptr<T>(y);
    for (int x = 0; x < size.width; ++x) bilinear<T>(src, rows[y], cols[x], out + x * channels);
  }
  return dst;
}

cv::Mat resize_linear(const cv::Mat& src, cv::Size size) {
  return src.depth() == CV_8U ? resize_linear_impl<uint8_t>(src, size) : resize_linear_impl<float>(src, size);
}

}  // namespace

InverseAffine skimage_rotation(double angle_deg, double cx, double cy) {
  const double theta = angle_deg * (M_PI / 180.0);  // numpy deg2rad
  const Mat3 t_plus{{{1, 0, cx}, {0, 1, cy}, {0, 0, 1}}};
  const Mat3 rot{{{std::cos(theta), -std::sin(theta), 0}, {std::sin(theta), std::cos(theta), 0}, {0, 0, 1}}};
  const Mat3 t_minus{{{1, 0, -cx}, {0, 1, -cy}, {0, 0, 1}}};
  // skimage: tform3 + tform2 + tform1 == T(c) @ (R @ T(-c)).
  const Mat3 m = matmul(t_plus, matmul(rot, t_minus));
  return InverseAffine{{m[0][0], m[0][1], m[0][2], m[1][0], m[1][1], m[1][2]}};
}

cv::Mat warp_bilinear_symmetric(const cv::Mat& src, const InverseAffine& map, cv::Size out_size, cv::Point offset) {
  check_supported(src, "warp_bilinear_symmetric");
  return src.depth() == CV_8U ? warp_impl<uint8_t>(src, map, out_size, offset)
                              : warp_impl<float>(src, map, out_size, offset);
}

int zoom_margin(int extent, double factor) { return static_cast<int>(extent * (1 - factor)) / 2; }

cv::Mat zoom_center(const cv::Mat& img, double factor) {
  check_supported(img, "zoom_center");
  GRASP_CHECK(factor > 0 && factor <= 1, "zoom_center: expected a factor in (0, 1], got ", factor);
  if (factor == 1.0) return img.clone();
  const int sr = zoom_margin(img.rows, factor), sc = zoom_margin(img.cols, factor);
  const cv::Mat centre = img(cv::Rect(sc, sr, img.cols - 2 * sc, img.rows - 2 * sr));
  return resize_linear(centre, img.size());
}

cv::Mat resize_to(const cv::Mat& img, cv::Size size) {
  check_supported(img, "resize_to");
  if (img.size() == size) return img.clone();
  if (size.width >= img.cols && size.height >= img.rows) return resize_linear(img, size);
  // Shrinking: area averaging in float, then the same truncation to uint8 as the reference casts.
  cv::Mat f, out;
  img.convertTo(f, CV_32F);
  cv::resize(f, out, size, 0, 0, cv::INTER_AREA);
  if (img.depth() != CV_8U) return out;
  cv::Mat u8(size, img.type());
  const int n = size.width * img.channels();
  for (int r = 0; r < size.height; ++r) {
    const float* in = out.ptr<float>(r);
    uint8_t* o = u8.ptr<uint8_t>(r);
    for (int i = 0; i < n; ++i) o[i] = static_cast<uint8_t>(std::clamp(in[i], 0.0f, 255.0f));
  }
  return u8;
}

}  // namespace grasp::data
