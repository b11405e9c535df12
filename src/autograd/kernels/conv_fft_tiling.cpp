// Overlap-save tile geometry and the cost model that picks the FFT tile size (and FFT vs GEMM).
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include "autograd/kernels/conv_fft_detail.h"
#include "common/check.h"

namespace grasp::kernels::fft {
namespace detail {
namespace {

// Single-thread cost constants (ns), fitted to conv1 / conv6 timings on the 2-core AVX-512
// development machine at several tile sizes (the tile term covers the lane FFT, split / merge and
// the strided tile loads and crops; it grows faster than n log n once tiles leave L1/L2).
constexpr double kTileNsPerNlogN = 0.075;  // per tile of n samples: kTile * n * log2(n) ...
constexpr double kTileNsPerSample = 0.3;   // ... + kSample * n
constexpr double kMacNs = 0.06;            // one complex multiply-add of the per-bin channel product
constexpr double kGemmFlopsPerNs = 140.0;  // sgemm, one thread, at typical conv shapes
constexpr double kIm2colNsPerElement = 0.15;  // writing and re-reading one column-buffer element
constexpr size_t kChunkBytes = size_t(64) << 20;  // spectra of one chunk (all channels)

// Candidate transform sizes for one axis (powers of two, at least k and 2), up to the first that
// covers the whole padded axis in one tile.
std::vector<int> axis_candidates(int padded, int k) {
  std::vector<int> out;
  for (int n = 2; n <= 1024; n *= 2) {
    if (n < k) continue;
    out.push_back(n);
    if (n >= padded) break;
  }
  return out;
}

double transform_ns(const Tiling& t) {
  const double n = double(t.Th) * t.Tw;
  const double cache = 1.0 + n / 16384.0;  // large tiles spill the work buffer out of L2
  return (kTileNsPerNlogN * n * std::log2(std::max(n, 2.0)) + kTileNsPerSample * n) * cache;
}

double round_up(double v, double m) { return std::ceil(v / m) * m; }

}  // namespace

Tiling make_tiling(const ConvGeom& g, int Th, int Tw) {
  GRASP_CHECK(Th >= g.kH && Tw >= g.kW && Tw >= 2 && (Th & (Th - 1)) == 0 && (Tw & (Tw - 1)) == 0,
              "fft conv: expected power-of-two tile sizes at least the kernel ", g.kH, "x", g.kW, ", got ", Th, "x",
              Tw);
  Tiling t;
  t.Th = Th, t.Tw = Tw, t.Vh = Th - g.kH + 1, t.Vw = Tw - g.kW + 1;
  t.tiles_h = (g.H_out() + t.Vh - 1) / t.Vh;
  t.tiles_w = (g.W_out() + t.Vw - 1) / t.Vw;
  return t;
}

int chunk_vectors(const Tiling& t, int channels, int total, const Options& opt) {
  if (opt.chunk_vectors > 0) return std::min(opt.chunk_vectors, total);
  const size_t per_vector = size_t(t.bins()) * channels * kBlockFloats * sizeof(float);
  return int(std::clamp<size_t>(kChunkBytes / std::max<size_t>(per_vector, 1), 1, size_t(total)));
}

double cost_ns(const ConvGeom& g, const Tiling& t) {
  // Tiles go through the FFT in lane vectors of 16 (two per transform); few lane vectors per
  // chunk make the channel products pay more for loading weights and reducing lanes.
  const double cols = double(g.N) * t.tiles();
  const double tiles = round_up(cols, kLanes) * (g.C_in + g.C_out) + round_up(double(g.C_in) * g.C_out, 32);
  const int total = int(round_up(cols, kLanes) / kLanes);
  const double per_chunk = std::min(chunk_vectors(t, g.C_in + g.C_out, total, {}), total);
  const double macs = double(t.bins()) * g.C_in * g.C_out * round_up(cols, kLanes) * (1.0 + 2.0 / per_chunk);
  return tiles * transform_ns(t) + macs * kMacNs;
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

double estimated_gemm_ns(const ConvGeom& g) {
  const bool pointwise = g.kH == 1 && g.kW == 1 && g.stride_h == 1 && g.stride_w == 1 && g.pad_h == 0 && g.pad_w == 0;
  const double col = pointwise ? 0.0 : double(g.N) * g.C_in * g.kH * g.kW * g.H_out() * g.W_out();
  return g.flops() / detail::kGemmFlopsPerNs + col * detail::kIm2colNsPerElement;
}

}  // namespace grasp::kernels::fft
