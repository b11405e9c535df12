// max_pool2d with each window's argmax saved (one byte) for the backward scatter.
#include <limits>
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>
#include <cstdint>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "autograd/kernels/scratch.h"
#include "autograd/node.h"
#include "autograd/ops.h"
#include "autograd/trace.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

struct PoolGeom {
  int64_t n, c, h, w, ho, wo;
  int kernel, stride, padding;
};

// Max of every window of one plane and the window offset ky * kernel + kx of that max: the first
// valid element is taken, then a later one replaces it when strictly larger or NaN (NaN
// propagates, as in PyTorch). Loops run over output columns for one (ky, kx) at a time, on float
// row buffers (offset -1 = unset) so the compare-and-blend vectorises; the valid output range of
// each kx is computed, not tested.
// ap (the offsets) may be null when no gradient is needed.
void pool_plane(const float* xp, const PoolGeom& g, float* yp, uint8_t* ap, std::vector<float>& buf) {
  buf.resize(2 * static_cast<size_t>(g.wo));
  float* __restrict best = buf.data();
  float* __restrict where = buf.data() + g.wo;
  for (int64_t oy = 0; oy < g.ho; ++oy) {
    for (int64_t ox = 0; ox < g.wo; ++ox) best[ox] = -std::numeric_limits<float>::infinity(), where[ox] = -1.f;
    for (int64_t ky = 0; ky < g.kernel; ++ky) {
      const int64_t iy = oy * g.stride - g.padding + ky;
      if (iy < 0 || iy >= g.h) continue;
      const float* row = xp + iy * g.w;
      for (int64_t kx = 0; kx < g.kernel; ++kx) {
        const int64_t shift = kx - g.padding;  // ix = ox * stride + shift
        const int64_t lo = std::max<int64_t>(0, (-shift + g.stride - 1) / g.stride);
        const int64_t hi = std::min<int64_t>(g.wo, shift >= g.w ? 0 : (g.w - 1 - shift) / g.stride + 1);
        const float k = static_cast<float>(ky * g.kernel + kx);
        if (g.stride == 1) {
          const float* __restrict r = row + shift;
          for (int64_t ox = lo; ox < hi; ++ox) {
            const float v = r[ox];
            const bool take = v > best[ox] || v != v || where[ox] < 0.f;
            best[ox] = take ? v : best[ox];
            where[ox] = take ? k : where[ox];
          }
        } else {
          for (int64_t ox = lo; ox < hi; ++ox) {
            const float v = row[ox * g.stride + shift];
            const bool take = v > best[ox] || v != v || where[ox] < 0.f;
            best[ox] = take ? v : best[ox];
            where[ox] = take ? k : where[ox];
          }
        }
      }
    }
    float* yrow = yp + oy * g.wo;
    for (int64_t ox = 0; ox < g.wo; ++ox) yrow[ox] = best[ox];
    if (!ap) continue;
    uint8_t* arow = ap + oy * g.wo;
    for (int64_t ox = 0; ox < g.wo; ++ox) arow[ox] = static_cast<uint8_t>(where[ox]);
  }
}

#if defined(__AVX512F__)
// pool_plane for kernel 3, stride 1, padding 1 (the inception pool branch), 16 output columns a
// vector straight from the plane: taps that fall on the padding are masked out of the loads and of
// the compare (the first *valid* element is taken, exactly as pool_plane does); the maxima and
// their offsets (as bytes) are stored with the row's tail masked. The same maxima and offsets as
// pool_plane (Engine.MaxPool2dMatchesNaiveLoopsWithTiesNanAndInfinity checks both against plain loops).
void pool_plane_3x3s1p1(const float* xp, const PoolGeom& g, float* yp, uint8_t* ap, std::vector<float>& buf) {
  // Separable: a window's maximum is the maximum over its three rows of each row's maximum over
  // three columns, and taking a row only when its maximum is strictly larger (or NaN) keeps the
  // first maximum in raster order (or the last NaN), as the tap-by-tap loop does. The rows' maxima
  // and their column taps kx ([h][chunks] vectors, 28 KB at 56 px) are computed once, not thrice.
  const int64_t w = g.w, h = g.h, chunks = (w + 15) / 16;
  buf.resize(static_cast<size_t>(2 * h * chunks * 16));
  float* row_max = buf.data();
  int32_t* row_kx = reinterpret_cast<int32_t*>(buf.data() + h * chunks * 16);
  const __m512 minus_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  for (int64_t c = 0; c < chunks; ++c) {
    const int64_t ox0 = c * 16, valid = std::min<int64_t>(16, w - ox0);
    // Lanes whose tap kx (input column ox - 1 + kx) lies inside the plane.
    const __mmask16 cols = __mmask16((1u << valid) - 1u);
    const __mmask16 ok[3] = {__mmask16(cols & (c == 0 ? 0xFFFEu : 0xFFFFu)), cols,
                             __mmask16((1u << std::clamp<int64_t>(w - 1 - ox0, 0, 16)) - 1u)};
    for (int64_t iy = 0; iy < h; ++iy) {
      const float* r = xp + iy * w + ox0 - 1;  // tap kx of column ox0 + j reads r[j + kx]
      __m512 best = minus_inf;
      __m512i where = _mm512_setzero_si512();
      __mmask16 have = 0;  // columns that took a valid tap already
      for (int kx = 0; kx < 3; ++kx) {
        const __m512 v = ok[kx] == 0xFFFF ? _mm512_loadu_ps(r + kx) : _mm512_maskz_loadu_ps(ok[kx], r + kx);
        const __mmask16 take = ok[kx] & (_mm512_cmp_ps_mask(v, best, _CMP_GT_OQ) |
                                         _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q) | __mmask16(~have));
        best = _mm512_mask_mov_ps(best, take, v);
        where = _mm512_mask_mov_epi32(where, take, _mm512_set1_epi32(kx));
        have |= take;
      }
      _mm512_storeu_ps(row_max + (iy * chunks + c) * 16, best);
      _mm512_storeu_si512(row_kx + (iy * chunks + c) * 16, where);
    }
  }
  for (int64_t oy = 0; oy < g.ho; ++oy) {
    for (int64_t c = 0; c < chunks; ++c) {
      const int64_t ox0 = c * 16, valid = std::min<int64_t>(16, w - ox0);
      const __mmask16 cols = __mmask16((1u << valid) - 1u);
      __m512 best = minus_inf;
      __m512i where = _mm512_setzero_si512();
      bool have = false;  // every valid column of a row holds a valid tap (kx = 1 at least)
      for (int64_t ky = 0; ky < 3; ++ky) {
        const int64_t iy = oy - 1 + ky;
        if (iy < 0 || iy >= h) continue;
        const __m512 v = _mm512_loadu_ps(row_max + (iy * chunks + c) * 16);
        const __m512i kx = _mm512_loadu_si512(row_kx + (iy * chunks + c) * 16);
        const __mmask16 take = have ? __mmask16(_mm512_cmp_ps_mask(v, best, _CMP_GT_OQ) |
                                                _mm512_cmp_ps_mask(v, v, _CMP_UNORD_Q))
                                    : __mmask16(0xFFFF);
        best = _mm512_mask_mov_ps(best, take, v);
        where = _mm512_mask_mov_epi32(where, take, _mm512_add_epi32(kx, _mm512_set1_epi32(int(ky * 3))));
        have = true;
      }
      if (valid == 16) _mm512_storeu_ps(yp + oy * g.wo + ox0, best);
      else _mm512_mask_storeu_ps(yp + oy * g.wo + ox0, cols, best);
      if (ap) _mm_mask_storeu_epi8(ap + oy * g.wo + ox0, cols, _mm512_cvtepi32_epi8(where));
    }
  }
}
#else
void pool_plane_3x3s1p1(const float* xp, const PoolGeom& g, float* yp, uint8_t* ap, std::vector<float>& buf) {
  pool_plane(xp, g, yp, ap, buf);
}
#endif

}  // namespace

// The window offset of each max is saved as one byte (kernel <= 15, offsets < 225), a quarter of an
// int32 index.
Tensor max_pool2d(const Tensor& x, int kernel, int stride, int padding) {
  GRASP_CHECK(x.dim() == 4, "max_pool2d: input should be [N, C, H, W], got ", x.shape());
  GRASP_CHECK(kernel >= 1 && kernel <= 15 && stride >= 1 && padding >= 0 && 2 * padding <= kernel,
              "max_pool2d: need 1 <= kernel <= 15, stride >= 1, 0 <= padding <= kernel/2, got kernel ", kernel,
              ", stride ", stride, ", padding ", padding);
  PoolGeom g{x.size(0), x.size(1), x.size(2), x.size(3), 0, 0, kernel, stride, padding};
  g.ho = (g.h + 2 * padding - kernel) / stride + 1;
  g.wo = (g.w + 2 * padding - kernel) / stride + 1;
  GRASP_CHECK(g.ho > 0 && g.wo > 0, "max_pool2d: kernel ", kernel, " larger than the padded input ", x.shape());
  Tensor y = Tensor::empty({g.n, g.c, g.ho, g.wo});
  const bool grad = needs_grad({x});
  // [N, C, Ho, Wo] window offsets of the maxima, one byte each, kept for backward; only when a
  // gradient is needed (from the block cache: no page faults in repeated steps)
  const int64_t outputs = g.n * g.c * g.ho * g.wo;
  auto argmax = grad ? std::make_shared<kernels::ScratchBuffer>(static_cast<size_t>(outputs + 3) / 4) : nullptr;
  uint8_t* argmax_base = grad ? reinterpret_cast<uint8_t*>(argmax->get()) : nullptr;
  const float* px = x.data();
  float* py = y.data();
  const bool three_by_three = kernel == 3 && stride == 1 && padding == 1;
#pragma omp parallel
  {
    std::vector<float> row_buffers;
#pragma omp for schedule(static)
    for (int64_t plane = 0; plane < g.n * g.c; ++plane)
      (three_by_three ? pool_plane_3x3s1p1 : pool_plane)(px + plane * g.h * g.w, g, py + plane * g.ho * g.wo,
                                                         argmax_base ? argmax_base + plane * g.ho * g.wo : nullptr,
                                                         row_buffers);
  }
  if (tracing())
    note_op("max_pool2d", y, {x}, {{"kernel", int64_t{kernel}}, {"stride", int64_t{stride}}, {"padding", int64_t{padding}}});
  if (!grad) return y;
  return record("max_pool2d", y, {x}, {}, [g, argmax](Node&, const Tensor& gy) -> std::vector<Tensor> {
    Tensor gx = Tensor::empty({g.n, g.c, g.h, g.w});  // zeroed plane by plane below, while in cache
    const float* pg = gy.data();
    float* pgx = gx.data();
    // Plane offset of window offset k from the window's top-left corner (no division per element).
    std::vector<int64_t> offset(static_cast<size_t>(g.kernel * g.kernel));
    for (int k = 0; k < g.kernel * g.kernel; ++k) offset[static_cast<size_t>(k)] = (k / g.kernel) * g.w + k % g.kernel;
    const int64_t* off = offset.data();
#pragma omp parallel for schedule(static)
    for (int64_t plane = 0; plane < g.n * g.c; ++plane) {
      const uint8_t* ap = reinterpret_cast<const uint8_t*>(argmax->get()) + plane * g.ho * g.wo;
      const float* gp = pg + plane * g.ho * g.wo;
      float* gxp = pgx + plane * g.h * g.w;
      std::fill(gxp, gxp + g.h * g.w, 0.f);
      for (int64_t oy = 0; oy < g.ho; ++oy) {
        // Plane index of the top-left corner of window (oy, 0) (negative in the padding); window ox
        // starts ox * stride further, and its maximum lies off[k] from there.
        const int64_t corner = (oy * g.stride - g.padding) * g.w - g.padding;
        const uint8_t* arow = ap + oy * g.wo;
        const float* grow = gp + oy * g.wo;
        for (int64_t ox = 0; ox < g.wo; ++ox) gxp[corner + ox * g.stride + off[arow[ox]]] += grow[ox];
      }
    }
    return {gx};
  });
}

}  // namespace grasp::ag
