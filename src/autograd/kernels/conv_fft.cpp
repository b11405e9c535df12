// Overlap-save FFT convolution kernels (forward, backward-input, backward-weight) on 32-tile lane FFTs.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <mutex>
#include <utility>

#include "autograd/kernels/chunked_sum.h"
#include "autograd/kernels/conv_fft_detail.h"
#include "autograd/kernels/lane_vec.h"
#include "autograd/kernels/scratch.h"
#include "common/check.h"

namespace grasp::kernels::fft {
namespace {

using detail::ConstLaneSpectrum;
using detail::kBlockFloats;
using detail::kLanes;
using detail::LaneFft;
using detail::LaneSpectrum;
using detail::PairSpectrum;
using detail::load_range;
using detail::splat;
using detail::store;
using detail::store_first;
using detail::transpose16;
using detail::vec;
using detail::load;
using detail::Tiling;

// Rows ahead that load_lanes prefetches.
constexpr int kPrefetchRows = 4;

// Transform tables per tile size, built once and shared (read-only) by all threads.
const LaneFft& lane_fft(int Th, int Tw) {
  static std::mutex mu;
  static std::map<std::pair<int, int>, std::unique_ptr<LaneFft>> cache;
  std::lock_guard<std::mutex> lock(mu);
  auto& slot = cache[{Th, Tw}];
  if (!slot) slot = std::make_unique<LaneFft>(Th, Tw);
  return *slot;
}

// A rectangle of one plane [H, W] read into a tile: rows row0 + [0, take_h), columns col0 + [0,
// take_w); samples outside the plane or the take range are zero.
struct Window {
  const float* plane = nullptr;  // null: an all-zero tile
  int H = 0, W = 0, row0 = 0, col0 = 0, take_h = 0, take_w = 0;
};

// Writes part `part` (0: real = group A, 1: imaginary = group B) of the work buffer: lane l
// gets window w[l]. Rows of 16 lanes are transposed in registers into lane vectors.
void load_lanes(const LaneFft& f, float* work, int part, const Window* w) {
  const ptrdiff_t rf = f.row_floats();
  int c_lo[kLanes], c_hi[kLanes];
  for (int l = 0; l < kLanes; ++l) {
    c_lo[l] = w[l].plane ? std::clamp(-w[l].col0, 0, w[l].take_w) : 0;
    c_hi[l] = w[l].plane ? std::clamp(w[l].W - w[l].col0, c_lo[l], w[l].take_w) : 0;
  }
  const vec zero = splat(0.0f);
  for (int r = 0; r < f.Th(); ++r) {
    const float* src[kLanes];
    for (int l = 0; l < kLanes; ++l) {
      const int ih = w[l].row0 + r;
      const bool inside = w[l].plane && r < w[l].take_h && ih >= 0 && ih < w[l].H;
      src[l] = inside ? w[l].plane + ptrdiff_t(ih) * w[l].W + w[l].col0 : nullptr;
    }
    // The 16 windows are 16 streams the hardware prefetcher does not follow: fetch rows ahead.
    for (int l = 0; l < kLanes; ++l)
      if (src[l] && r + kPrefetchRows < w[l].take_h && w[l].row0 + r + kPrefetchRows < w[l].H)
        for (int c = c_lo[l]; c < c_hi[l]; c += 16) __builtin_prefetch(src[l] + kPrefetchRows * ptrdiff_t(w[l].W) + c);
    float* dst = work + r * rf + part * kLanes;
    for (int cb = 0; cb < f.Tw(); cb += kLanes) {
      vec v[kLanes];
      for (int l = 0; l < kLanes; ++l) {
        const int lo = std::clamp(c_lo[l] - cb, 0, kLanes), hi = std::clamp(c_hi[l] - cb, lo, kLanes);
        v[l] = src[l] && hi > lo ? load_range(src[l] + cb, lo, hi) : zero;
      }
      transpose16(v);
      const int n = std::min(kLanes, f.Tw() - cb);
      for (int c = 0; c < n; ++c) store(dst + (cb + c) * kBlockFloats, v[c]);
    }
  }
}

// Crops the tiles of part `part` out of the work buffer: lane l's rows [0, nr[l]) and columns
// [0, nc[l]) go to dst[l] (row stride ld) plus bias; lanes with a null dst are skipped.
void crop_lanes(const LaneFft& f, const float* work, int part, float* const* dst, const int* nr, const int* nc,
                ptrdiff_t ld, float bias) {
  const ptrdiff_t rf = f.row_floats();
  int max_nr = 0, max_nc = 0;
  for (int l = 0; l < kLanes; ++l)
    if (dst[l]) max_nr = std::max(max_nr, nr[l]), max_nc = std::max(max_nc, nc[l]);
  const vec zero = splat(0.0f), vb = splat(bias);
  for (int r = 0; r < max_nr; ++r) {
    const float* src = work + r * rf + part * kLanes;
    for (int cb = 0; cb < max_nc; cb += kLanes) {
      vec v[kLanes];
      for (int c = 0; c < kLanes; ++c) v[c] = cb + c < f.Tw() ? load(src + (cb + c) * kBlockFloats) : zero;
      transpose16(v);
      for (int l = 0; l < kLanes; ++l)
        if (dst[l] && r < nr[l] && nc[l] > cb) store_first(dst[l] + r * ld + cb, v[l] + vb, std::min(kLanes, nc[l] - cb));
    }
  }
}

// The tiles of a batch: column col = n * tiles + tile, grouped into lane vectors of 16 columns.
struct Columns {
  const ConvGeom& g;
  const Tiling& t;
  long count() const { return long(g.N) * t.tiles(); }
  int vectors() const { return int((count() + kLanes - 1) / kLanes); }
  // Window of padded-input channel c of column col (the tile's receptive field).
  Window input(const float* x, int channels, int c, long col) const {
    const int n = int(col / t.tiles()), tile = int(col % t.tiles());
    const int th = tile / t.tiles_w, tw = tile % t.tiles_w;
    return {x + (size_t(n) * channels + c) * g.H * g.W, g.H, g.W, th * t.Vh - g.pad_h, tw * t.Vw - g.pad_w,
            t.Th, t.Tw};
  }
  // Window of output-gradient channel c of column col (the tile's valid outputs, zero-padded).
  Window output(const float* gy, int c, long col) const {
    const int n = int(col / t.tiles()), tile = int(col % t.tiles());
    const int th = tile / t.tiles_w, tw = tile % t.tiles_w, Ho = g.H_out(), Wo = g.W_out();
    return {gy + (size_t(n) * g.C_out + c) * Ho * Wo, Ho, Wo, th * t.Vh, tw * t.Vw, t.Vh, t.Vw};
  }
};

// Spectra [bin][channel][vector] of one chunk: `vectors` lane vectors of tiles per channel, as
// float32 blocks or (pairs, the bf16 products' operands) bfloat16 pair blocks of half the size,
// with bin 0 also kept in float32 (dc_bin: [channel][vector] blocks).
struct ChunkSpectra {
  int channels, vectors, block;  // block: floats per lane vector
  ScratchBuffer data, dc;
  ChunkSpectra(int bins, int channels_, int vectors_, bool pairs = false)
      : channels(channels_),
        vectors(vectors_),
        block(pairs ? kLanes : kBlockFloats),
        data(size_t(bins) * channels_ * vectors_ * block),
        dc(pairs ? size_t(channels_) * vectors_ * kBlockFloats : 0) {}
  bool in_pairs() const { return block == kLanes; }
  ptrdiff_t bin_stride() const { return ptrdiff_t(channels) * vectors * block; }
  float* bin(int b) const { return data.get() + b * bin_stride(); }
  const uint32_t* pair_bin(int b) const { return reinterpret_cast<const uint32_t*>(bin(b)); }
  LaneSpectrum group(int c, int v) const {
    float* re = data.get() + (ptrdiff_t(c) * vectors + v) * block;
    return {re, re + kLanes, bin_stride()};
  }
  PairSpectrum pairs(int c, int v) const {
    return {reinterpret_cast<uint32_t*>(data.get() + (ptrdiff_t(c) * vectors + v) * block), bin_stride(),
            dc.get() + (ptrdiff_t(c) * vectors + v) * kBlockFloats};
  }
  const float* dc_bin() const { return dc.get(); }
};

// Weight-shaped spectra [bin][co * C_in + ci] as planar real / imaginary scalars (entries padded to 32).
struct WeightSpectra {
  int entries, padded;
  ScratchBuffer re, im;
  WeightSpectra(int bins, int entries_)
      : entries(entries_), padded((entries_ + 31) / 32 * 32), re(size_t(bins) * padded), im(size_t(bins) * padded) {}
  int groups() const { return padded / kLanes; }
  LaneSpectrum group(int q) const { return {re.get() + q * kLanes, im.get() + q * kLanes, padded}; }
};

ConstLaneSpectrum as_const(const LaneSpectrum& s) { return {s.re, s.im, s.stride}; }

// Forward transforms of lane groups 2j and 2j + 1 (group B may not exist: count odd) into spectra.
// window_of(q, lane) gives the tile of lane `lane` of group q; split(work, q, has_b) stores the
// half spectra of groups q and (has_b) q + 1.
template <typename WindowOf, typename Split>
void transform_pairs(const LaneFft& f, float* work, int groups, WindowOf window_of, Split split) {
  const int pairs = (groups + 1) / 2;
#pragma omp for schedule(static)
  for (int j = 0; j < pairs; ++j) {
    for (int part = 0; part < 2; ++part) {
      const int q = 2 * j + part;
      Window w[kLanes];
      if (q < groups)
        for (int lane = 0; lane < kLanes; ++lane) w[lane] = window_of(q, lane);
      load_lanes(f, work, part, w);
    }
    f.forward(work);
    split(work, 2 * j, 2 * j + 1 < groups);
  }
}

// Forward transforms of `channels` x nv lane vectors of tiles (columns from v0 * 16) into S;
// window(c, col) is channel c's tile of column col.
template <typename WindowOfColumn>
void transform_chunk(const LaneFft& f, float* work, const Columns& cols, int v0, int nv, int channels,
                     const ChunkSpectra& S, WindowOfColumn window) {
  transform_pairs(
      f, work, channels * nv,
      [&](int q, int lane) {
        const long col = long(v0 + q % nv) * kLanes + lane;
        return col < cols.count() ? window(q / nv, col) : Window{};
      },
      [&](const float* w, int q, bool has_b) {
        if (S.in_pairs())
          detail::split_bf16(f, w, S.pairs(q / nv, q % nv), has_b ? S.pairs((q + 1) / nv, (q + 1) % nv) : PairSpectrum{},
                             1.0f);
        else
          f.split(w, S.group(q / nv, q % nv), has_b ? S.group((q + 1) / nv, (q + 1) % nv) : LaneSpectrum{}, 1.0f);
      });
}

// Inverse transforms of lane-group pairs; sink(q, part) reads group q's tiles out of the work buffer.
template <typename SourceOf, typename Sink>
void inverse_pairs(const LaneFft& f, float* work, int groups, SourceOf source_of, Sink sink) {
  const int pairs = (groups + 1) / 2;
#pragma omp for schedule(static)
  for (int j = 0; j < pairs; ++j) {
    const bool has_b = 2 * j + 1 < groups;
    f.merge(work, source_of(2 * j), has_b ? source_of(2 * j + 1) : ConstLaneSpectrum{});
    f.inverse(work);
    sink(2 * j, 0);
    if (has_b) sink(2 * j + 1, 1);
  }
}

// Spectra of the zero-padded kernels w[C_out, C_in, kH, kW], times scale.
void weight_spectra(const ConvGeom& g, const LaneFft& f, float* work, const float* w, float scale, WeightSpectra& W) {
  const int kk = g.kH * g.kW;
  transform_pairs(
      f, work, W.groups(),
      [&](int q, int lane) {
        const int e = q * kLanes + lane;
        return e < W.entries ? Window{w + size_t(e) * kk, g.kH, g.kW, 0, 0, g.kH, g.kW} : Window{};
      },
      [&](const float* wk, int q, bool has_b) { f.split(wk, W.group(q), has_b ? W.group(q + 1) : LaneSpectrum{}, scale); });
}

// The two passes that read the spectra of x's input tiles: the correlation y = x * w (+ bias), the
// conv forward (with flipped weights also the input gradient), and the weight gradient gw (+ gbias)
// against gy. One call may run both (a transposed convolution's backward): x's tiles are
// transformed once per chunk for the two.
struct CorrelateJob {
  const float* w;
  const float* bias;
  float* y;
};
struct WeightGradJob {
  const float* gy;
  float* gw;
  float* gbias;
};

// Wall seconds of a stage, added to *into when profiling (into non-null; otherwise no clock is read):
// start() before it, lap() after it, read on thread 0 after a barrier, so it is the time of the
// stage all threads just finished.
struct StageClock {
  double* into;
  std::chrono::steady_clock::time_point t0{};
  void start() {
    if (into) t0 = std::chrono::steady_clock::now();
  }
  void lap() {
    if (!into) return;
#pragma omp barrier
#pragma omp master
    *into += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

void tile_pass(const ConvGeom& g, const float* x, const CorrelateJob* fwd, const WeightGradJob* wg, const Options& opt,
               double* seconds_fwd = nullptr, double* seconds_wg = nullptr) {
  const Tiling t = detail::pick_tiling(g, opt);
  const LaneFft& f = lane_fft(t.Th, t.Tw);
  const Columns cols{g, t};
  const int bins = f.bins(), total = cols.vectors();
  const int chunk = detail::chunk_vectors(t, g.C_in + (fwd ? g.C_out : 0) + (wg ? g.C_out : 0), total, opt);
  const int Ho = g.H_out(), Wo = g.W_out();
  const float scale = 1.0f / (float(t.Th) * t.Tw);
  const bool bf16 = conv_precision() == ConvPrecision::bf16;  // X, W and G rounded, products on vdpbf16ps
  const int fb = fwd ? bins : 0, wb = wg ? bins : 0;
  WeightSpectra W(fb, g.C_out * g.C_in), GW(wb, g.C_out * g.C_in);
  ScratchBuffer w_re(bf16 ? size_t(fb) * W.padded : 0), w_im(bf16 ? size_t(fb) * W.padded : 0);
  auto* const wp_re = reinterpret_cast<uint32_t*>(w_re.get());
  auto* const wp_im = reinterpret_cast<uint32_t*>(w_im.get());
  ChunkSpectra X(bins, g.C_in, chunk, bf16), Y(fb, g.C_out, chunk), G(wb, g.C_out, chunk, bf16);
#pragma omp parallel
  {
    ScratchBuffer work(f.work_floats());
    StageClock clock_fwd{seconds_fwd}, clock_wg{seconds_wg};
    clock_fwd.start();
    if (fwd) {
      weight_spectra(g, f, work.get(), fwd->w, scale, W);
      if (bf16) {
#pragma omp for schedule(static)
        for (int b = 0; b < bins; ++b)
          detail::conj_weight_pairs(W.re.get() + b * W.padded, W.im.get() + b * W.padded, W.padded,
                                    wp_re + b * W.padded, wp_im + b * W.padded);
      }
    }
    if (wg) {
#pragma omp for schedule(static)
      for (int b = 0; b < bins; ++b)  // padding entries: zero tiles through the inverse transforms
        for (int e = GW.entries; e < GW.padded; ++e) GW.re[size_t(b) * GW.padded + e] = GW.im[size_t(b) * GW.padded + e] = 0.0f;
    }
    for (int v0 = 0; v0 < total; v0 += chunk) {
      const int nv = std::min(chunk, total - v0);
      if (v0 > 0) clock_fwd.start();  // the first chunk's x transforms join the weight spectra's stage
      transform_chunk(f, work.get(), cols, v0, nv, g.C_in, X,
                      [&](int c, long col) { return cols.input(x, g.C_in, c, col); });
      if (fwd) {
#pragma omp for schedule(static)
        for (int b = 0; b < bins; ++b) {  // Y[co][v] = sum_ci conj(W[co][ci]) X[ci][v]
          // Bin 0 stays float32 in bf16 too: the tiles' sums and the kernels' sums are the coherent
          // part of the spectra (rounding them moves every output of a tile alike: measured on the
          // authors' conv1 and a real Cornell image, it doubled the error against the bf16 GEMM's).
          if (bf16 && b == 0)
            detail::scalar_block_gemm(g.C_out, nv, g.C_in, true, W.re.get(), W.im.get(), g.C_in, 1, X.dc_bin(),
                                      X.vectors, 1, Y.bin(0), Y.vectors, 1);
          else if (bf16)
            detail::scalar_pair_gemm(g.C_out, nv, g.C_in, wp_re + b * W.padded, wp_im + b * W.padded, g.C_in, 1,
                                     X.pair_bin(b), X.vectors, 1, Y.bin(b), Y.vectors, 1);
          else
            detail::scalar_block_gemm(g.C_out, nv, g.C_in, true, W.re.get() + b * W.padded,
                                      W.im.get() + b * W.padded, g.C_in, 1, X.bin(b), X.vectors, 1, Y.bin(b),
                                      Y.vectors, 1);
        }
        inverse_pairs(
            f, work.get(), g.C_out * nv, [&](int q) { return as_const(Y.group(q / nv, q % nv)); },
            [&](int q, int part) {
              const int co = q / nv;
              float* dst[kLanes];
              int nr[kLanes], nc[kLanes];
              for (int lane = 0; lane < kLanes; ++lane) {
                const long col = long(v0 + q % nv) * kLanes + lane;
                dst[lane] = nullptr, nr[lane] = nc[lane] = 0;
                if (col >= cols.count()) continue;
                const int n = int(col / t.tiles()), tile = int(col % t.tiles());
                const int r0 = (tile / t.tiles_w) * t.Vh, c0 = (tile % t.tiles_w) * t.Vw;
                nr[lane] = std::min(t.Vh, Ho - r0), nc[lane] = std::min(t.Vw, Wo - c0);
                dst[lane] = fwd->y + (size_t(n) * g.C_out + co) * Ho * Wo + size_t(r0) * Wo + c0;
              }
              crop_lanes(f, work.get(), part, dst, nr, nc, Wo, fwd->bias ? fwd->bias[co] : 0.0f);
            });
      }
      clock_fwd.lap();  // x's transforms count with the correlation (which always needs them)
      if (wg) {
        clock_wg.start();
        transform_chunk(f, work.get(), cols, v0, nv, g.C_out, G,
                        [&](int c, long col) { return cols.output(wg->gy, c, col); });
#pragma omp for schedule(static)
        for (int b = 0; b < bins; ++b) {  // GW[co][ci] += sum over tiles of conj(G[co]) X[ci]
          float *o_re = GW.re.get() + b * GW.padded, *o_im = GW.im.get() + b * GW.padded;
          if (bf16 && b == 0)  // bin 0 in float32, as for Y
            detail::reduce_block_gemm(g.C_out, g.C_in, nv, G.dc_bin(), G.vectors, 1, X.dc_bin(), X.vectors, 1, o_re,
                                      o_im, g.C_in, 1, v0 > 0);
          else if (bf16)
            detail::reduce_pair_gemm(g.C_out, g.C_in, nv, G.pair_bin(b), G.vectors, 1, X.pair_bin(b), X.vectors, 1,
                                     o_re, o_im, g.C_in, 1, v0 > 0);
          else
            detail::reduce_block_gemm(g.C_out, g.C_in, nv, G.bin(b), G.vectors, 1, X.bin(b), X.vectors, 1, o_re, o_im,
                                      g.C_in, 1, v0 > 0);
        }
        clock_wg.lap();
      }
    }
    if (!wg) continue_past_weight_grad:;
    if (wg) {
      clock_wg.start();
      const int kk = g.kH * g.kW;
      inverse_pairs(
          f, work.get(), GW.groups(), [&](int q) { return as_const(GW.group(q)); },
          [&](int q, int part) {
            for (int lane = 0; lane < kLanes; ++lane) {
              const int e = q * kLanes + lane;
              if (e >= GW.entries) break;
              const float* src = work.get() + LaneFft::offset(f.row_floats(), 0, 0, part, lane);
              for (int kh = 0; kh < g.kH; ++kh)
                for (int kw = 0; kw < g.kW; ++kw)
                  wg->gw[size_t(e) * kk + kh * g.kW + kw] = src[kh * f.row_floats() + kw * kBlockFloats] * scale;
            }
          });
      if (wg->gbias) {
        const size_t HWo = size_t(Ho) * Wo;
#pragma omp for schedule(static)
        for (int co = 0; co < g.C_out; ++co) {
          double sum = 0.0;
          for (int n = 0; n < g.N; ++n) sum += chunked_sum(wg->gy + (size_t(n) * g.C_out + co) * HWo, int64_t(HWo));
          wg->gbias[co] = float(sum);
        }
      }
      clock_wg.lap();
    }
  }
}

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y,
                    const Options& opt) {
  const CorrelateJob fwd{w, bias, y};
  tile_pass(g, x, &fwd, nullptr, opt);
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx, const Options& opt) {
  GRASP_CHECK(fft_supports(g), "fft conv: expected stride 1, got ", g.stride_h, "x", g.stride_w);
  // For stride 1, gx is the correlation of gy (padded by k - 1 - p) with the kernels rotated by
  // 180 degrees and with C_in and C_out swapped.
  ConvGeom gt = g;
  gt.C_in = g.C_out, gt.C_out = g.C_in, gt.H = g.H_out(), gt.W = g.W_out();
  gt.pad_h = g.kH - 1 - g.pad_h, gt.pad_w = g.kW - 1 - g.pad_w;
  const int kk = g.kH * g.kW;
  ScratchBuffer wt(size_t(g.C_out) * g.C_in * kk);
  for (int co = 0; co < g.C_out; ++co)
    for (int ci = 0; ci < g.C_in; ++ci) {
      const float* src = w + (size_t(co) * g.C_in + ci) * kk;
      float* dst = wt.get() + (size_t(ci) * g.C_out + co) * kk;
      for (int i = 0; i < kk; ++i) dst[i] = src[kk - 1 - i];
    }
  const CorrelateJob fwd{wt.get(), nullptr, gx};
  tile_pass(gt, gy, &fwd, nullptr, opt);
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias,
                            const Options& opt) {
  const WeightGradJob wg{gy, gw, gbias};
  tile_pass(g, x, nullptr, &wg, opt);
}

void conv2d_forward_and_backward_weight(const ConvGeom& g, const float* x, const float* w, float* y, const float* gy,
                                        float* gw, float* gbias, const Options& opt, double* seconds_forward,
                                        double* seconds_weight) {
  const CorrelateJob fwd{w, nullptr, y};
  const WeightGradJob wg{gy, gw, gbias};
  tile_pass(g, x, &fwd, &wg, opt, seconds_forward, seconds_weight);
}

}  // namespace grasp::kernels::fft
