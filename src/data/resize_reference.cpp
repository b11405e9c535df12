// scikit-image 0.19 resize (Gaussian anti-aliasing + scipy.ndimage.zoom order 1), operation by operation.
#include "data/resize_reference.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

#include "common/check.h"

// numpy and scipy round every product before adding it; keep -march=native from fusing a * b + c
// into one multiply-add here, or near-integer uint8 results truncate differently.
#if defined(__clang__)
#pragma clang fp contract(off)
#else
#pragma GCC optimize("fp-contract=off")
#endif

namespace grasp::data {
namespace {

// numpy's pairwise summation of a contiguous float64 array (ndarray.sum()).
double pairwise_sum(const double* a, size_t n) {
  if (n < 8) {
    double res = 0.0;
    for (size_t i = 0; i < n; ++i) res += a[i];
    return res;
  }
  if (n <= 128) {
    double r[8];
    for (int j = 0; j < 8; ++j) r[j] = a[j];
    size_t i = 8;
    for (; i < n - n % 8; i += 8)
      for (int j = 0; j < 8; ++j) r[j] += a[i + j];
    double res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += a[i];
    return res;
  }
  size_t n2 = n / 2;
  n2 -= n2 % 8;
  return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

// scipy.ndimage 'mirror' (numpy 'reflect', OpenCV BORDER_REFLECT_101) index extension.
inline long mirror_index(long i, long n) {
  if (n <= 1) return 0;
  const long period = 2 * n - 2;
  i %= period;
  if (i < 0) i += period;
  return i < n ? i : period - i;
}

// scipy.ndimage map_coordinate for mode 'mirror': folds a coordinate outside [0, n - 1] back in.
double mirror_coordinate(double in, long n) {
  if (n <= 1) return 0.0;
  const long sz2 = 2 * n - 2;
  if (in < 0) {
    in = static_cast<double>(sz2 * static_cast<long>(-in / sz2)) + in;
    in = in <= 1 - n ? in + sz2 : -in;
  } else if (in > n - 1) {
    in -= static_cast<double>(sz2 * static_cast<long>(in / sz2));
    if (in >= n) in = sz2 - in;
  }
  return in;
}

// One output sample of the order-1 zoom along an axis: two source indices and their weights.
struct Tap {
  long i0 = 0, i1 = 0;
  double w0 = 1, w1 = 0;
};

// scipy.ndimage.zoom(grid_mode=True) along one axis: coordinate (k + 0.5) * (in / out) - 0.5,
// mirrored into range; neighbours floor and floor + 1 (mirrored); weights 1 - t and 1 - (1 - t).
std::vector<Tap> zoom_taps(long in, long out) {
  const double zoom = static_cast<double>(in) / static_cast<double>(out);
  std::vector<Tap> taps(out);
  for (long k = 0; k < out; ++k) {
    double cc = static_cast<double>(k);
    cc += 0.5;
    cc *= zoom;
    cc -= 0.5;
    cc = mirror_coordinate(cc, in);
    const double fl = std::floor(cc);
    Tap& t = taps[k];
    t.i0 = mirror_index(static_cast<long>(fl), in);
    t.i1 = mirror_index(static_cast<long>(fl) + 1, in);
    t.w0 = 1.0 - (cc - fl);
    t.w1 = 1.0 - t.w0;
  }
  return taps;
}

// scipy's symmetric NI_Correlate1D at sample i of a strided line: x[i] w0, then
// (x[i - k] + x[i + k]) w_k for k = radius down to 1, accumulated in float64.
inline double correlate_at(const double* line, long n, long i, long stride, const std::vector<double>& w) {
  double acc = line[i * stride] * w[0];
  for (long k = static_cast<long>(w.size()) - 1; k >= 1; --k)
    acc += (line[mirror_index(i - k, n) * stride] + line[mirror_index(i + k, n) * stride]) * w[k];
  return acc;
}

// T is the pixel type; the working float type is float64 for uint8 images (skimage converts them)
// and float32 for float32 ones (kept as they are), so values are rounded to F wherever scipy
// writes an array.
template <typename T>
cv::Mat resize_impl(const cv::Mat& img, cv::Size size, const std::vector<double>& w_rows,
                    const std::vector<double>& w_cols) {
  using F = std::conditional_t<std::is_same_v<T, float>, float, double>;
  const auto as_f = [](double v) { return static_cast<double>(static_cast<F>(v)); };
  const long rows = img.rows, cols = img.cols, ch = img.channels(), row_len = cols * ch;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;  // the clip range: the input's
  for (long r = 0; r < rows; ++r) {
    const T* p = img.ptr<T>(static_cast<int>(r));
    for (long i = 0; i < row_len; ++i) lo = std::min(lo, double(p[i])), hi = std::max(hi, double(p[i]));
  }
  const std::vector<Tap> row_taps = zoom_taps(rows, size.height), col_taps = zoom_taps(cols, size.width);
  // Only the samples the zoom reads are filtered (each filtered value depends on the input alone):
  // slot[i] is the compact index of needed row / column i, -1 when unused.
  std::vector<long> row_slot(rows, -1), col_slot(cols, -1), needed_rows, needed_cols;
  for (const Tap& t : row_taps)
    for (long i : {t.i0, t.i1})
      if (row_slot[i] < 0) row_slot[i] = static_cast<long>(needed_rows.size()), needed_rows.push_back(i);
  for (const Tap& t : col_taps)
    for (long i : {t.i0, t.i1})
      if (col_slot[i] < 0) col_slot[i] = static_cast<long>(needed_cols.size()), needed_cols.push_back(i);

  // Anti-aliasing, axis 0 (along columns) first, then axis 1 (along rows); never across channels.
  // pass1 [needed rows][cols * ch]; filtered [needed rows][needed cols * ch].
  const long n_rows = static_cast<long>(needed_rows.size()), n_cols = static_cast<long>(needed_cols.size());
  std::vector<double> pass1(static_cast<size_t>(n_rows * row_len));
  std::vector<double> column(rows);
  for (long i = 0; i < row_len; ++i) {
    for (long r = 0; r < rows; ++r) column[r] = static_cast<double>(img.ptr<T>(static_cast<int>(r))[i]);
    for (long j = 0; j < n_rows; ++j)
      pass1[j * row_len + i] =
          w_rows.empty() ? column[needed_rows[j]] : as_f(correlate_at(column.data(), rows, needed_rows[j], 1, w_rows));
  }
  std::vector<double> filtered(static_cast<size_t>(n_rows * n_cols * ch));
  for (long j = 0; j < n_rows; ++j)
    for (long m = 0; m < n_cols; ++m)
      for (long k = 0; k < ch; ++k) {
        const double* line = pass1.data() + j * row_len + k;
        filtered[(j * n_cols + m) * ch + k] =
            w_cols.empty() ? line[needed_cols[m] * ch] : as_f(correlate_at(line, cols, needed_cols[m], ch, w_cols));
      }

  cv::Mat out(size, img.type());
  for (int y = 0; y < size.height; ++y) {
    const Tap& ty = row_taps[y];
    const double* r0 = filtered.data() + row_slot[ty.i0] * n_cols * ch;
    const double* r1 = filtered.data() + row_slot[ty.i1] * n_cols * ch;
    T* o = out.ptr<T>(y);
    for (int x = 0; x < size.width; ++x) {
      const Tap& tx = col_taps[x];
      const long c0 = col_slot[tx.i0] * ch, c1 = col_slot[tx.i1] * ch;
      for (long k = 0; k < ch; ++k) {
        // scipy's loop over the 2 x 2 neighbourhood, last axis fastest: value * w_row * w_col
        // (the channel axis adds value * 1 and value * 0 terms, which change nothing).
        double t = 0.0;
        t += r0[c0 + k] * ty.w0 * tx.w0;
        t += r0[c1 + k] * ty.w0 * tx.w1;
        t += r1[c0 + k] * ty.w1 * tx.w0;
        t += r1[c1 + k] * ty.w1 * tx.w1;
        t = std::clamp(as_f(t), lo, hi);
        o[x * ch + k] = static_cast<T>(t);  // astype: uint8 truncated toward zero
      }
    }
  }
  return out;
}

void check_image(const cv::Mat& img, cv::Size size) {
  GRASP_CHECK(img.type() == CV_8UC1 || img.type() == CV_8UC3 || img.type() == CV_32FC1 || img.type() == CV_32FC3,
              "resize_reference: expected a CV_8UC1/3 or CV_32FC1/3 image, got OpenCV type ", img.type());
  GRASP_CHECK(!img.empty(), "resize_reference: expected a non-empty image, got ", img.cols, " x ", img.rows);
  GRASP_CHECK(size.width > 0 && size.height > 0, "resize_reference: expected a positive size, got ", size.width, " x ",
              size.height);
}

}  // namespace

std::vector<double> reference_gaussian_kernel(double sigma, double truncate, double (*exp_fn)(double)) {
  GRASP_CHECK(sigma >= 0 && std::isfinite(sigma), "reference_gaussian_kernel: expected a finite sigma >= 0, got ",
              sigma);
  if (sigma <= 1e-15) return {};  // gaussian_filter skips the axis
  const long radius = static_cast<long>(truncate * sigma + 0.5);
  if (radius <= 0) return {1.0};
  const double coef = -0.5 / (sigma * sigma);
  std::vector<double> phi(static_cast<size_t>(2 * radius + 1));
  for (long x = -radius; x <= radius; ++x) {
    const double arg = coef * static_cast<double>(x * x);
    phi[x + radius] = exp_fn ? exp_fn(arg) : std::exp(arg);
  }
  const double sum = pairwise_sum(phi.data(), phi.size());
  std::vector<double> w(static_cast<size_t>(radius + 1));
  for (long k = 0; k <= radius; ++k) w[k] = phi[k + radius] / sum;
  return w;
}

double reference_antialias_sigma(int in, int out) {
  return std::max(0.0, (static_cast<double>(in) / static_cast<double>(out) - 1) / 2);
}

cv::Mat resize_reference(const cv::Mat& img, cv::Size size, const std::vector<double>& row_kernel,
                         const std::vector<double>& col_kernel) {
  check_image(img, size);
  if (img.size() == size) return img.clone();
  return img.depth() == CV_8U ? resize_impl<uint8_t>(img, size, row_kernel, col_kernel)
                              : resize_impl<float>(img, size, row_kernel, col_kernel);
}

cv::Mat resize_reference(const cv::Mat& img, cv::Size size) {
  check_image(img, size);
  if (img.size() == size) return img.clone();
  return resize_reference(img, size, reference_gaussian_kernel(reference_antialias_sigma(img.rows, size.height)),
                          reference_gaussian_kernel(reference_antialias_sigma(img.cols, size.width)));
}

}  // namespace grasp::data
