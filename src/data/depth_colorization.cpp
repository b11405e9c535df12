// RGB-guided depth fill after Levin, Lischinski & Weiss (2004): a sparse SPD solve with CHOLMOD.
#include <cholmod.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <opencv2/imgproc.hpp>

#include "common/check.h"
#include "data/depth_fill.h"

namespace grasp::data {
namespace {

// Owns a cholmod_common for one solve.
struct CholmodCommon {
  cholmod_common c;
  CholmodCommon() { cholmod_start(&c); }
  ~CholmodCommon() { cholmod_finish(&c); }
  CholmodCommon(const CholmodCommon&) = delete;
  CholmodCommon& operator=(const CholmodCommon&) = delete;
};

struct Offset {
  int dy, dx;
};

// Grayscale guide in [0, 1], [H, W] CV_64F.
cv::Mat guide_luma(const cv::Mat& guide, cv::Size size) {
  GRASP_CHECK(guide.size() == size, "fill_depth_colorization: expected a guide image of ", size.width, "x",
              size.height, ", got ", guide.cols, "x", guide.rows);
  cv::Mat gray;
  if (guide.type() == CV_8UC3)
    cv::cvtColor(guide, gray, cv::COLOR_BGR2GRAY);
  else if (guide.type() == CV_8UC1)
    gray = guide;
  else
    GRASP_FAIL("fill_depth_colorization: expected a CV_8UC3 (BGR) or CV_8UC1 guide, got type ", guide.type());
  cv::Mat luma;
  gray.convertTo(luma, CV_64F, 1.0 / 255.0);
  return luma;
}

// Per-pixel affinity scale c_r = 2 sigma_r^2 (see ColorizationOptions), [H, W] CV_64F.
cv::Mat affinity_scales(const cv::Mat& luma, const ColorizationOptions& o) {
  const int h = luma.rows, w = luma.cols, R = o.radius;
  cv::Mat scale(h, w, CV_64F);
  const double log_001 = std::log(0.01);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double y0 = luma.at<double>(r, c);
      double sum = 0, sum2 = 0, min_d2 = std::numeric_limits<double>::infinity();
      int count = 0;
      for (int dy = -R; dy <= R; ++dy) {
        const int rr = r + dy;
        if (rr < 0 || rr >= h) continue;
        const double* row = luma.ptr<double>(rr);
        for (int dx = -R; dx <= R; ++dx) {
          const int cc = c + dx;
          if (cc < 0 || cc >= w) continue;
          const double y = row[cc];
          sum += y;
          sum2 += y * y;
          ++count;
          if (dy != 0 || dx != 0) min_d2 = std::min(min_d2, (y - y0) * (y - y0));
        }
      }
      const double mean = sum / count;
      const double var = std::max(0.0, sum2 / count - mean * mean);
      double s = o.variance_scale * var;
      if (std::isfinite(min_d2)) s = std::max(s, -min_d2 / log_001);
      scale.at<double>(r, c) = std::max(s, o.min_variance);
    }
  }
  return scale;
}

// Builds the CHOLMOD lower-triangular matrix from per-unknown slot values (slot 0 = diagonal,
// then `half` offsets in raster order) and solves A x = rhs.
std::vector<double> solve_spd(const std::vector<double>& slots, const std::vector<Offset>& half,
                              const std::vector<int>& unknown_pixels, const std::vector<int>& index_of,
                              const std::vector<double>& rhs, int h, int w) {
  const int n = static_cast<int>(unknown_pixels.size());
  const size_t nslots = half.size();
  size_t nnz = 0;
  for (size_t k = 0; k < slots.size(); ++k) nnz += (k % nslots == 0 || slots[k] != 0.0);
  CholmodCommon cm;
  cholmod_sparse* A = cholmod_allocate_sparse(n, n, nnz, 1, 1, -1, CHOLMOD_REAL, &cm.c);
  GRASP_CHECK(A, "fill_depth_colorization: CHOLMOD could not allocate ", nnz, " nonzeros");
  int* Ap = static_cast<int*>(A->p);
  int* Ai = static_cast<int*>(A->i);
  double* Ax = static_cast<double*>(A->x);
  size_t pos = 0;
  for (int j = 0; j < n; ++j) {
    Ap[j] = static_cast<int>(pos);
    const int py = unknown_pixels[j] / w, px = unknown_pixels[j] % w;
    for (size_t k = 0; k < nslots; ++k) {
      const double v = slots[j * nslots + k];
      if (k != 0 && v == 0.0) continue;
      const int qy = py + half[k].dy, qx = px + half[k].dx;
      if (qy < 0 || qy >= h || qx < 0 || qx >= w) continue;
      const int i = index_of[qy * w + qx];
      if (i < 0) continue;
      Ai[pos] = i;
      Ax[pos] = v;
      ++pos;
    }
  }
  Ap[n] = static_cast<int>(pos);
  cholmod_dense* b = cholmod_allocate_dense(n, 1, n, CHOLMOD_REAL, &cm.c);
  std::copy(rhs.begin(), rhs.end(), static_cast<double*>(b->x));
  // AMD ordering and a simplicial factor: with the reference BLAS of this system the supernodal
  // factor was 2-4x slower on 125k-unknown systems (docs/depth_fill.md), and METIS cost more to order.
  cm.c.nmethods = 1;
  cm.c.method[0].ordering = CHOLMOD_AMD;
  cm.c.supernodal = CHOLMOD_SIMPLICIAL;
  cholmod_factor* L = cholmod_analyze(A, &cm.c);
  GRASP_CHECK(L, "fill_depth_colorization: cholmod_analyze failed (status ", cm.c.status, ")");
  cholmod_factorize(A, L, &cm.c);
  const bool posdef = cm.c.status == CHOLMOD_OK && L->minor == static_cast<size_t>(n);
  cholmod_dense* x = posdef ? cholmod_solve(CHOLMOD_A, L, b, &cm.c) : nullptr;
  std::vector<double> result;
  if (x) result.assign(static_cast<double*>(x->x), static_cast<double*>(x->x) + n);
  cholmod_free_dense(&x, &cm.c);
  cholmod_free_factor(&L, &cm.c);
  cholmod_free_dense(&b, &cm.c);
  cholmod_free_sparse(&A, &cm.c);
  GRASP_CHECK(posdef, "fill_depth_colorization: the system over ", n,
              " unknown pixels is not positive definite (CHOLMOD status ", cm.c.status, ")");
  GRASP_CHECK(!result.empty(), "fill_depth_colorization: cholmod_solve failed");
  return result;
}

// Offsets (dy, dx) with raster order >= 0 inside a (2 reach + 1)^2 square: diagonal first.
std::vector<Offset> half_stencil(int reach) {
  std::vector<Offset> half;
  for (int dy = 0; dy <= reach; ++dy)
    for (int dx = -reach; dx <= reach; ++dx)
      if (dy > 0 || dx >= 0) half.push_back({dy, dx});
  return half;
}

}  // namespace

ColorizationEnergy parse_colorization_energy(const std::string& name) {
  if (name == "levin") return ColorizationEnergy::kLevinRows;
  if (name == "levin-unknown") return ColorizationEnergy::kLevinUnknownRows;
  if (name == "laplacian") return ColorizationEnergy::kLaplacian;
  GRASP_FAIL("colorization energy: expected levin, levin-unknown or laplacian, got \"", name, "\"");
}

std::string to_string(ColorizationEnergy energy) {
  switch (energy) {
    case ColorizationEnergy::kLevinRows: return "levin";
    case ColorizationEnergy::kLevinUnknownRows: return "levin-unknown";
    case ColorizationEnergy::kLaplacian: return "laplacian";
  }
  return "?";
}

cv::Mat fill_depth_colorization(const cv::Mat& depth, const cv::Mat& guide, const ColorizationOptions& o) {
  GRASP_CHECK(depth.type() == CV_32FC1 && !depth.empty(),
              "fill_depth_colorization: expected a non-empty CV_32FC1 depth image, got type ", depth.type());
  GRASP_CHECK(o.radius >= 1 && o.radius <= 3, "fill_depth_colorization: expected radius in [1, 3], got ", o.radius);
  const int h = depth.rows, w = depth.cols, R = o.radius;
  const cv::Mat missing = missing_depth_mask(depth);  // [H, W] CV_8U
  std::vector<int> index_of(static_cast<size_t>(h) * w, -1);
  std::vector<int> unknown_pixels;
  for (int p = 0; p < h * w; ++p)
    if (missing.data[p]) {
      index_of[p] = static_cast<int>(unknown_pixels.size());
      unknown_pixels.push_back(p);
    }
  cv::Mat out = depth.clone();  // [H, W]
  if (unknown_pixels.empty()) return out;
  GRASP_CHECK(unknown_pixels.size() < static_cast<size_t>(h) * w,
              "fill_depth_colorization: every pixel is missing, nothing to propagate");

  const cv::Mat luma = guide_luma(guide, depth.size());
  const cv::Mat scale = affinity_scales(luma, o);
  const float* D = depth.ptr<float>(0);
  const double* Y = luma.ptr<double>(0);
  const double* S = scale.ptr<double>(0);
  auto weight = [&](int p, int q) { return std::exp(-(Y[p] - Y[q]) * (Y[p] - Y[q]) / S[p]) + o.weight_floor; };
  const int n = static_cast<int>(unknown_pixels.size());
  std::vector<double> rhs(n, 0.0);
  std::vector<double> slots;
  std::vector<Offset> half;

  if (o.energy == ColorizationEnergy::kLaplacian) {
    half = half_stencil(R);
    // Offset -> slot for the forward half of the window.
    slots.assign(static_cast<size_t>(n) * half.size(), 0.0);
    for (int j = 0; j < n; ++j) {
      const int p = unknown_pixels[j], py = p / w, px = p % w;
      for (int dy = -R; dy <= R; ++dy)
        for (int dx = -R; dx <= R; ++dx) {
          if (dy == 0 && dx == 0) continue;
          const int qy = py + dy, qx = px + dx;
          if (qy < 0 || qy >= h || qx < 0 || qx >= w) continue;
          const int q = qy * w + qx;
          const double wsym = std::sqrt(weight(p, q) * weight(q, p));
          slots[j * half.size()] += wsym;
          if (index_of[q] < 0) {
            rhs[j] += wsym * D[q];
          } else if (q > p) {
            const size_t k = static_cast<size_t>(dy) * (2 * R + 1) + (dx + R) - R;  // index in half
            slots[j * half.size() + k] -= wsym;
          }
        }
    }
  } else {
    // Rows: every pixel whose window holds an unknown. Normal equations over the unknown columns.
    const int reach = 2 * R, side = 2 * reach + 1;
    half = half_stencil(reach);
    std::vector<int> slot_of(static_cast<size_t>(side) * side, -1);
    for (size_t k = 0; k < half.size(); ++k) slot_of[(half[k].dy + reach) * side + half[k].dx + reach] = static_cast<int>(k);
    slots.assign(static_cast<size_t>(n) * half.size(), 0.0);
    cv::Mat rows_mask = missing;
    if (o.energy == ColorizationEnergy::kLevinRows)
      cv::dilate(missing, rows_mask, cv::Mat::ones(2 * R + 1, 2 * R + 1, CV_8U));
    struct Entry {
      int pixel, index;
      double coef;
    };
    std::vector<Entry> unknowns;
    std::vector<double> wts;
    for (int r = 0; r < h * w; ++r) {
      if (!rows_mask.data[r]) continue;
      const int ry = r / w, rx = r % w;
      double wsum = 0;
      wts.clear();
      for (int dy = -R; dy <= R; ++dy)
        for (int dx = -R; dx <= R; ++dx) {
          const int qy = ry + dy, qx = rx + dx;
          if ((dy == 0 && dx == 0) || qy < 0 || qy >= h || qx < 0 || qx >= w) continue;
          const double wq = weight(r, qy * w + qx);
          wts.push_back(wq);
          wsum += wq;
        }
      unknowns.clear();
      double known_sum = 0;  // sum over known pixels of coef * D
      size_t k = 0;
      for (int dy = -R; dy <= R; ++dy)
        for (int dx = -R; dx <= R; ++dx) {
          const int qy = ry + dy, qx = rx + dx;
          if (qy < 0 || qy >= h || qx < 0 || qx >= w) continue;
          const int q = qy * w + qx;
          const double coef = (dy == 0 && dx == 0) ? 1.0 : -wts[k++] / wsum;
          if (index_of[q] < 0)
            known_sum += coef * D[q];
          else
            unknowns.push_back({q, index_of[q], coef});
        }
      for (size_t a = 0; a < unknowns.size(); ++a) {
        const Entry& ea = unknowns[a];
        rhs[ea.index] -= ea.coef * known_sum;
        const int ay = ea.pixel / w, ax = ea.pixel % w;
        for (size_t b = a; b < unknowns.size(); ++b) {  // raster order: b's pixel >= a's pixel
          const Entry& eb = unknowns[b];
          const int dy = eb.pixel / w - ay, dx = eb.pixel % w - ax;
          slots[static_cast<size_t>(ea.index) * half.size() + slot_of[(dy + reach) * side + dx + reach]] +=
              ea.coef * eb.coef;
        }
      }
    }
  }

  const std::vector<double> x = solve_spd(slots, half, unknown_pixels, index_of, rhs, h, w);
  float* O = out.ptr<float>(0);
  for (int j = 0; j < n; ++j) O[unknown_pixels[j]] = static_cast<float>(x[j]);
  return out;
}

}  // namespace grasp::data
