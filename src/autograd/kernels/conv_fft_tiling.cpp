// Overlap-save tile geometry and the cost model that picks the FFT tile size (and FFT vs GEMM).
#include <cmath>
#include <limits>
#include <vector>

#include "autograd/kernels/conv_fft_detail.h"
#include "common/check.h"

namespace grasp::kernels::fft {
namespace detail {
namespace {

// Single-thread cost constants (ns), measured on the 2-core AVX-512 development machine with
// bench/conv_bench (FFTW r2c/c2r, tile copies, and the complex block GEMM at 3x3 register tiles).
constexpr double kFftNsPerNlogN = 0.12;  // one r2c or c2r of n samples ~ kFft * n * log2(n)
constexpr double kCopyNsPerSample = 0.25;  // tile extraction / scatter into spectral blocks / crop
constexpr double kMacNs = 0.085;           // one complex multiply-add of the per-bin channel product
constexpr double kGemmFlopsPerNs = 85.0;   // im2col + Eigen GEMM, one thread, at typical conv shapes

// Even transform sizes with prime factors 2, 3, 5, 7 (fast in FFTW), up to 1024.
const std::vector<int>& smooth_sizes() {
  static const std::vector<int> sizes = [] {
    std::vector<int> out;
    for (int n = 8; n <= 1024; n += 2) {
      int m = n;
      for (int p : {2, 3, 5, 7})
        while (m % p == 0) m /= p;
      if (m == 1) out.push_back(n);
    }
    return out;
  }();
  return sizes;
}

// Candidate transform sizes for one axis: at least k (one valid output per tile), at most the
// smallest size that covers the whole padded axis in one tile.
std::vector<int> axis_candidates(int padded, int k) {
  std::vector<int> out;
  for (int n : smooth_sizes()) {
    if (n < k) continue;
    out.push_back(n);
    if (n >= padded) break;
  }
  return out;
}

double transform_ns(const Tiling& t) {
  const double n = double(t.Th) * t.Tw;
  return kFftNsPerNlogN * n * std::log2(n) + kCopyNsPerSample * n;
}

}  // namespace

Tiling make_tiling(const ConvGeom& g, int Th, int Tw) {
  GRASP_CHECK(Th >= g.kH && Tw >= g.kW, "fft conv: expected a tile at least the kernel ", g.kH, "x", g.kW,
              ", got ", Th, "x", Tw);
  Tiling t;
  t.Th = Th, t.Tw = Tw, t.Vh = Th - g.kH + 1, t.Vw = Tw - g.kW + 1;
  t.tiles_h = (g.H_out() + t.Vh - 1) / t.Vh;
  t.tiles_w = (g.W_out() + t.Vw - 1) / t.Vw;
  return t;
}

double cost_ns(const ConvGeom& g, const Tiling& t) {
  const double cols = double(g.N) * t.tiles();
  const double transforms = cols * (g.C_in + g.C_out) + double(g.C_in) * g.C_out;
  const double macs = double(t.blocks()) * kLanes * g.C_in * g.C_out * cols;
  return transforms * transform_ns(t) + macs * kMacNs;
}

Tiling pick_tiling(const ConvGeom& g, const Options& opt) {
  GRASP_CHECK(fft_supports(g), "fft conv: expected stride 1, got ", g.stride_h, "x", g.stride_w);
  GRASP_CHECK(g.H_out() >= 1 && g.W_out() >= 1, "fft conv: empty output ", g.H_out(), "x", g.W_out());
  const auto hs = axis_candidates(g.H + 2 * g.pad_h, g.kH), ws = axis_candidates(g.W + 2 * g.pad_w, g.kW);
  Tiling best;
  double best_cost = std::numeric_limits<double>::infinity();
  for (int th : opt.tile_h > 0 ? std::vector<int>{opt.tile_h} : hs)
    for (int tw : opt.tile_w > 0 ? std::vector<int>{opt.tile_w} : ws) {
      const Tiling t = make_tiling(g, th, tw);
      const double c = cost_ns(g, t);
      if (c < best_cost) best_cost = c, best = t;
    }
  return best;
}

}  // namespace detail

Options choose_tile(const ConvGeom& g) {
  const detail::Tiling t = detail::pick_tiling(g, {});
  return {t.Th, t.Tw};
}

double estimated_ns(const ConvGeom& g, const Options& tile) { return detail::cost_ns(g, detail::pick_tiling(g, tile)); }

double estimated_gemm_ns(const ConvGeom& g) { return g.flops() / detail::kGemmFlopsPerNs; }

}  // namespace grasp::kernels::fft
