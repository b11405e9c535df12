// im2col / col2im + register-blocked SGEMM (or bf16 GEMM, whose stride-2 forwards read the input in place), tiled over output rows, parallel with OpenMP.
#include <omp.h>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cstring>
#include <vector>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/chunked_sum.h"
#include "autograd/kernels/conv.h"
#include "autograd/kernels/lane_vec.h"
#include "autograd/kernels/scratch.h"
#include "autograd/kernels/sgemm.h"

namespace grasp::kernels::gemm {
namespace {

// Column buffer budget per thread (floats): 2 MB keeps a tile in L2/L3 next to the GEMM panels.
constexpr size_t kColBudgetFloats = size_t(1) << 19;

int ceil_div(int a, int b) { return (a + b - 1) / b; }

// The backward passes tile as if for this many threads whatever the real count: their sums over
// tiles then have one order on every machine (the forward's results do not depend on its tiling).
constexpr int kTilingThreads = 8;

// Output rows per tile and tile count per image for one geometry.
struct RowTiling {
  int rows = 1, tiles = 1;
};

// Tiles of whole output rows: the column buffer stays within budget, there are enough tiles to
// keep every thread busy at small batch, and each tile has at least min_rows rows.
RowTiling row_tiling(const ConvGeom& g, int min_rows, int threads = omp_get_max_threads()) {
  const int Ho = g.H_out(), Wo = g.W_out();
  const size_t K = size_t(g.C_in) * g.kH * g.kW;
  int rows = int(std::max<size_t>(1, kColBudgetFloats / std::max<size_t>(1, K * Wo)));
  const int want_tiles = ceil_div(2 * threads, g.N);
  rows = std::min(rows, ceil_div(Ho, want_tiles));
  rows = std::clamp(std::max(rows, min_rows), 1, Ho);
  return {rows, ceil_div(Ho, rows)};
}

// A 1x1, stride-1, unpadded conv reads x directly as its column matrix (no im2col).
bool is_pointwise(const ConvGeom& g) {
  return g.kH == 1 && g.kW == 1 && g.stride_h == 1 && g.stride_w == 1 && g.pad_h == 0 && g.pad_w == 0;
}

// Output columns [lo, hi) whose input column ow*s - p + k lies inside [0, W).
void valid_cols(int W, int Wo, int s, int p, int k, int& lo, int& hi) {
  lo = std::min(Wo, std::max(0, ceil_div(p - k, s)));
  hi = std::min(Wo, (W - 1 + p - k) / s + 1);
  if (W - 1 + p - k < 0) hi = 0;
  if (hi < lo) hi = lo;
}

// d[ow] = src[2 * ow] for ow in [lo, hi); src[i] may be read for i <= last only.
void gather_even(const float* src, int lo, int hi, int last, float* d) {
  int ow = lo;
#if defined(__AVX512F__)
  const __m512i even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
  for (; ow + 16 <= hi && 2 * ow + 31 <= last; ow += 16) {
    const __m512 a = _mm512_loadu_ps(src + 2 * ow), b = _mm512_loadu_ps(src + 2 * ow + 16);
    _mm512_storeu_ps(d + ow, _mm512_permutex2var_ps(a, even, b));
  }
#endif
  for (; ow < hi; ++ow) d[ow] = src[2 * ow];
}

// d[2 * ow] += s[ow] for ow in [lo, hi); d[i] may be touched for i <= last only.
void scatter_add_even(const float* s, int lo, int hi, int last, float* d) {
  int ow = lo;
#if defined(__AVX512F__)
  const __m512i spread_lo = _mm512_setr_epi32(0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7);
  const __m512i spread_hi = _mm512_setr_epi32(8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13, 13, 14, 14, 15, 15);
  const __mmask16 even = 0x5555;
  for (; ow + 16 <= hi && 2 * ow + 31 <= last; ow += 16) {
    const __m512 v = _mm512_loadu_ps(s + ow);
    float* p = d + 2 * ow;
    _mm512_storeu_ps(p, _mm512_add_ps(_mm512_loadu_ps(p), _mm512_maskz_permutexvar_ps(even, spread_lo, v)));
    _mm512_storeu_ps(p + 16, _mm512_add_ps(_mm512_loadu_ps(p + 16), _mm512_maskz_permutexvar_ps(even, spread_hi, v)));
  }
#endif
  for (; ow < hi; ++ow) d[2 * ow] += s[ow];
}

// col[K = C_in*kH*kW, nr*Wo] from image xn [C_in, H, W] for output rows [r0, r0 + nr).
void im2col(const ConvGeom& g, const float* xn, int r0, int nr, float* col) {
  const int Wo = g.W_out(), cols = nr * Wo, sh = g.stride_h, sw = g.stride_w;
  for (int ci = 0; ci < g.C_in; ++ci)
    for (int kh = 0; kh < g.kH; ++kh)
      for (int kw = 0; kw < g.kW; ++kw) {
        float* dst = col + size_t((ci * g.kH + kh) * g.kW + kw) * cols;
        int lo, hi;
        valid_cols(g.W, Wo, sw, g.pad_w, kw, lo, hi);
        for (int r = 0; r < nr; ++r) {
          float* d = dst + size_t(r) * Wo;
          const int ih = (r0 + r) * sh - g.pad_h + kh;
          if (ih < 0 || ih >= g.H) {
            std::memset(d, 0, sizeof(float) * Wo);
            continue;
          }
          const float* src = xn + (size_t(ci) * g.H + ih) * g.W - g.pad_w + kw;
          std::fill(d, d + lo, 0.0f);
          if (sw == 1) std::memcpy(d + lo, src + lo, sizeof(float) * (hi - lo));
          else if (sw == 2) gather_even(src, lo, hi, g.W - 1 + g.pad_w - kw, d);
          else
            for (int ow = lo; ow < hi; ++ow) d[ow] = src[ow * sw];
          std::fill(d + hi, d + Wo, 0.0f);
        }
      }
}

// gxn[C_in, H, W] += col2im(col) for output rows [r0, r0 + nr) (the adjoint of im2col).
void col2im_add(const ConvGeom& g, const float* col, int r0, int nr, float* gxn) {
  const int Wo = g.W_out(), cols = nr * Wo, sh = g.stride_h, sw = g.stride_w;
  for (int ci = 0; ci < g.C_in; ++ci)
    for (int kh = 0; kh < g.kH; ++kh)
      for (int kw = 0; kw < g.kW; ++kw) {
        const float* src = col + size_t((ci * g.kH + kh) * g.kW + kw) * cols;
        int lo, hi;
        valid_cols(g.W, Wo, sw, g.pad_w, kw, lo, hi);
        for (int r = 0; r < nr; ++r) {
          const int ih = (r0 + r) * sh - g.pad_h + kh;
          if (ih < 0 || ih >= g.H) continue;
          const float* s = src + size_t(r) * Wo;
          float* d = gxn + (size_t(ci) * g.H + ih) * g.W - g.pad_w + kw;
          if (sw == 1) {
            for (int ow = lo; ow < hi; ++ow) d[ow] += s[ow];
          } else if (sw == 2) {
            scatter_add_even(s, lo, hi, g.W - 1 + g.pad_w - kw, d);
          } else {
            for (int ow = lo; ow < hi; ++ow) d[ow * sw] += s[ow];
          }
        }
      }
}

// The GEMM of the current precision: sgemm, or bgemm under ConvPrecision::bf16 (same contract).
using GemmFn = void (*)(int, int, int, const float*, ptrdiff_t, ptrdiff_t, const float*, ptrdiff_t, float*, ptrdiff_t,
                        bool);
GemmFn gemm_fn() { return conv_precision() == ConvPrecision::bf16 ? &bgemm : &sgemm; }

// Uninitialized per-thread scratch from the pool.
ScratchBuffer scratch(size_t n) { return ScratchBuffer(n); }

// dst[cols, rows] = src[rows, cols] (row stride lds): 16 x 16 blocks transposed in registers, the
// ragged edges (and the whole of it without AVX-512) blocked so both sides stay in L1.
void transpose_tile(const float* src, ptrdiff_t lds, int rows, int cols, float* dst) {
#if defined(__AVX512F__)
  const int rows16 = rows / 16 * 16, cols16 = cols / 16 * 16;
  for (int r0 = 0; r0 < rows16; r0 += 16)
    for (int c0 = 0; c0 < cols16; c0 += 16) {
      fft::detail::vec v[16];
      for (int i = 0; i < 16; ++i) v[i] = fft::detail::loadu(src + (r0 + i) * lds + c0);
      fft::detail::transpose16(v);
      for (int i = 0; i < 16; ++i) fft::detail::storeu(dst + ptrdiff_t(c0 + i) * rows + r0, v[i]);
    }
  // The rest: rows past rows16 for every column, columns past cols16 for the rows before.
  for (int r = rows16; r < rows; ++r)
    for (int c = 0; c < cols; ++c) dst[ptrdiff_t(c) * rows + r] = src[r * lds + c];
  for (int r = 0; r < rows16; ++r)
    for (int c = cols16; c < cols; ++c) dst[ptrdiff_t(c) * rows + r] = src[r * lds + c];
#else
  constexpr int kB = 64;
  for (int c0 = 0; c0 < cols; c0 += kB) {
    const int c1 = std::min(cols, c0 + kB);
    for (int r = 0; r < rows; ++r) {
      const float* s = src + r * lds;
      for (int c = c0; c < c1; ++c) dst[ptrdiff_t(c) * rows + r] = s[c];
    }
  }
#endif
}

}  // namespace

void conv2d_forward(const ConvGeom& g, const float* x, const float* w, const float* bias, float* y) {
  const GemmFn mm = gemm_fn();
  const int Ho = g.H_out(), Wo = g.W_out();
  const size_t HW = size_t(g.H) * g.W, HWo = size_t(Ho) * Wo;
  const int K = g.C_in * g.kH * g.kW;
  const RowTiling t = row_tiling(g, 1);
  const bool direct = is_pointwise(g);
  const bool implicit = !direct && conv_precision() == ConvPrecision::bf16 &&
                        bgemm_im2col_supports(g.stride_h, g.stride_w, g.kW);
  const int items = g.N * t.tiles;
#pragma omp parallel
  {
    auto col = scratch(direct || implicit ? 0 : size_t(K) * t.rows * Wo);
#pragma omp for schedule(dynamic, 1)
    for (int it = 0; it < items; ++it) {
      const int n = it / t.tiles, r0 = (it % t.tiles) * t.rows, nr = std::min(t.rows, Ho - r0);
      const int cols = nr * Wo;
      const float* xn = x + size_t(n) * g.C_in * HW;
      float* yt = y + size_t(n) * g.C_out * HWo + size_t(r0) * Wo;  // [C_out, cols], row stride HWo
      if (direct) {
        mm(g.C_out, cols, K, w, K, 1, xn + size_t(r0) * Wo, ptrdiff_t(HW), yt, ptrdiff_t(HWo), false);
      } else if (implicit) {  // bf16, stride 2, even kernel width: the GEMM packs B straight from x
        const Im2colB b{xn, g.C_in, g.H, g.W, g.kH, g.kW, g.pad_h, g.pad_w, Wo, r0};
        bgemm_im2col_b(g.C_out, cols, K, w, K, 1, b, yt, ptrdiff_t(HWo), false);
      } else {
        im2col(g, xn, r0, nr, col.get());
        mm(g.C_out, cols, K, w, K, 1, col.get(), cols, yt, ptrdiff_t(HWo), false);
      }
      if (bias)
        for (int co = 0; co < g.C_out; ++co) {
          float* row = yt + co * HWo;
          for (int i = 0; i < cols; ++i) row[i] += bias[co];
        }
    }
  }
}

void conv2d_backward_input(const ConvGeom& g, const float* gy, const float* w, float* gx) {
  const GemmFn mm = gemm_fn();
  const int Ho = g.H_out(), Wo = g.W_out();
  const size_t HW = size_t(g.H) * g.W, HWo = size_t(Ho) * Wo;
  const int K = g.C_in * g.kH * g.kW;
  // Tiles two apart never touch the same input rows, so even and odd tiles run in two phases. The
  // overlapping rows of neighbour tiles are added in tile order, so the tiling must not depend on
  // the thread count (kTilingThreads): the same bits on any machine.
  const RowTiling t = row_tiling(g, ceil_div(g.kH, g.stride_h), kTilingThreads);
  const bool direct = is_pointwise(g);
  const size_t planes = size_t(g.N) * g.C_in;
  // A(k, co) = w[co * K + k]. The bf16 GEMM packs A for every tile: strided along co that is a
  // scalar gather per value, so it gets W^T [K, C_out] once here and packs with vector loads (the
  // same values: the same bits). sgemm reads A unpacked and keeps w.
  const bool transpose_w = conv_precision() == ConvPrecision::bf16;
  ScratchBuffer wt(transpose_w ? size_t(K) * g.C_out : 0);
  if (transpose_w) transpose_tile(w, K, g.C_out, K, wt.get());
  const float* a = transpose_w ? wt.get() : w;
  const ptrdiff_t a_i = transpose_w ? g.C_out : 1, a_p = transpose_w ? 1 : K;
#pragma omp parallel
  {
    if (!direct) {
#pragma omp for schedule(static)
      for (size_t p = 0; p < planes; ++p) std::memset(gx + p * HW, 0, sizeof(float) * HW);
    }
    auto col = scratch(direct ? 0 : size_t(K) * t.rows * Wo);
    for (int phase = 0; phase < 2; ++phase) {
      const int per_image = (t.tiles - phase + 1) / 2;
      const int items = g.N * per_image;
#pragma omp for schedule(dynamic, 1)
      for (int it = 0; it < items; ++it) {
        const int n = it / per_image, tile = 2 * (it % per_image) + phase;
        const int r0 = tile * t.rows, nr = std::min(t.rows, Ho - r0), cols = nr * Wo;
        const float* gyt = gy + size_t(n) * g.C_out * HWo + size_t(r0) * Wo;  // [C_out, cols], stride HWo
        float* gxn = gx + size_t(n) * g.C_in * HW;
        // col[K, cols] = W^T gy.
        if (direct) {
          mm(K, cols, g.C_out, a, a_i, a_p, gyt, ptrdiff_t(HWo), gxn + size_t(r0) * Wo, ptrdiff_t(HW), false);
        } else {
          mm(K, cols, g.C_out, a, a_i, a_p, gyt, ptrdiff_t(HWo), col.get(), cols, false);
          col2im_add(g, col.get(), r0, nr, gxn);
        }
      }
    }
  }
}

void conv2d_backward_weight(const ConvGeom& g, const float* x, const float* gy, float* gw, float* gbias) {
  const GemmFn mm = gemm_fn();
  const int Ho = g.H_out(), Wo = g.W_out();
  const size_t HW = size_t(g.H) * g.W, HWo = size_t(Ho) * Wo;
  const int K = g.C_in * g.kH * g.kW;
  // The same sums in the same order whatever the thread count, so that a run is the same on 1 or
  // 16 cores: row tiles as if for kTilingThreads threads, and the (image, tile) items summed in
  // kGroups contiguous groups, each into its own partial gw^T [K, C_out] and [C_out], the groups
  // then added in order. Threads take whole groups.
  constexpr int kGroups = 8;
  const RowTiling t = row_tiling(g, 1, kTilingThreads);
  const bool direct = is_pointwise(g);
  const int items = g.N * t.tiles;
  const int groups = std::min(items, kGroups);
  std::vector<ScratchBuffer> part_w;
  for (int i = 0; i < groups; ++i) part_w.emplace_back(size_t(K) * g.C_out);
  std::vector<std::vector<double>> part_b(groups, std::vector<double>(g.C_out, 0.0));
#pragma omp parallel
  {
    auto col = scratch(direct ? 0 : size_t(K) * t.rows * Wo);
    auto gyt = scratch(size_t(g.C_out) * t.rows * Wo);
#pragma omp for schedule(dynamic, 1)
    for (int grp = 0; grp < groups; ++grp) {
      float* gwt = part_w[grp].get();
      std::fill(gwt, gwt + size_t(K) * g.C_out, 0.0f);
      const int first = int(int64_t(grp) * items / groups), last = int(int64_t(grp + 1) * items / groups);
      for (int it = first; it < last; ++it) {
        const int n = it / t.tiles, r0 = (it % t.tiles) * t.rows, nr = std::min(t.rows, Ho - r0);
        const int cols = nr * Wo;
        const float* xn = x + size_t(n) * g.C_in * HW;
        const float* gy_tile = gy + size_t(n) * g.C_out * HWo + size_t(r0) * Wo;
        transpose_tile(gy_tile, ptrdiff_t(HWo), g.C_out, cols, gyt.get());  // [cols, C_out]
        // gw^T[K, C_out] += col[K, cols] gy^T[cols, C_out].
        if (direct) {
          mm(K, g.C_out, cols, xn + size_t(r0) * Wo, ptrdiff_t(HW), 1, gyt.get(), g.C_out, gwt, g.C_out, true);
        } else {
          im2col(g, xn, r0, nr, col.get());
          mm(K, g.C_out, cols, col.get(), cols, 1, gyt.get(), g.C_out, gwt, g.C_out, true);
        }
        if (gbias)
          for (int co = 0; co < g.C_out; ++co) part_b[grp][co] += chunked_sum(gy_tile + co * HWo, cols);
      }
    }
  }
  for (int co = 0; co < g.C_out; ++co)
    for (int k = 0; k < K; ++k) {
      float s = 0.0f;
      for (int i = 0; i < groups; ++i) s += part_w[i][size_t(k) * g.C_out + co];
      gw[size_t(co) * K + k] = s;
    }
  if (gbias) {
    for (int co = 0; co < g.C_out; ++co) {
      double s = 0.0;
      for (int i = 0; i < groups; ++i) s += part_b[i][co];
      gbias[co] = float(s);
    }
  }
}

}  // namespace grasp::kernels::gemm
