// bfloat16 arithmetic of the FFT conv path (ConvPrecision::bf16): spectra rounded to (re, im) pairs, per-bin channel products on vdpbf16ps.
#include <immintrin.h>

#include "autograd/kernels/bf16_pairs.h"
#include "autograd/kernels/conv_fft_detail.h"

namespace grasp::kernels::fft::detail {

GRASP_BF16_TARGET void split_bf16(const LaneFft& f, const float* work, PairSpectrum a, PairSpectrum b, float scale) {
  const int hw = f.Tw() / 2 + 1;
  const __m512 h = _mm512_set1_ps(0.5f * scale);
  for (int u = 0; u < f.Th(); ++u)
    for (int v = 0; v < hw; ++v) {
      const auto [p, q] = f.split_sources(work, u, v);
      const __m512 pr = _mm512_load_ps(p), pi = _mm512_load_ps(p + kLanes);
      const __m512 nr = _mm512_load_ps(q), ni = _mm512_load_ps(q + kLanes);
      const ptrdiff_t bin = ptrdiff_t(u) * hw + v;
      // LaneFft::split's arithmetic (A = (Z[k] + conj Z[-k]) / 2, B = (Z[k] - conj Z[-k]) / 2i), then rounded.
      _mm512_store_si512(a.p + bin * a.stride, interleave_rows(_mm512_mul_ps(_mm512_add_ps(pr, nr), h),
                                                               _mm512_mul_ps(_mm512_sub_ps(pi, ni), h)));
      if (b.p)
        _mm512_store_si512(b.p + bin * b.stride, interleave_rows(_mm512_mul_ps(_mm512_add_ps(pi, ni), h),
                                                                 _mm512_mul_ps(_mm512_sub_ps(nr, pr), h)));
      if (bin == 0) {  // Z[0] is its own mirror: A[0] = re Z[0], B[0] = im Z[0], both real
        const __m512 s = _mm512_set1_ps(scale), zero = _mm512_setzero_ps();
        _mm512_store_ps(a.dc, _mm512_mul_ps(pr, s));
        _mm512_store_ps(a.dc + kLanes, zero);
        if (b.p) {
          _mm512_store_ps(b.dc, _mm512_mul_ps(pi, s));
          _mm512_store_ps(b.dc + kLanes, zero);
        }
      }
    }
}

GRASP_BF16_TARGET void conj_weight_pairs(const float* re, const float* im, size_t n, uint32_t* to_re, uint32_t* to_im) {
  for (size_t e = 0; e < n; e += kLanes) {
    const __m512 r = _mm512_loadu_ps(re + e), i = _mm512_loadu_ps(im + e);
    _mm512_storeu_si512(to_re + e, interleave_rows(r, i));
    _mm512_storeu_si512(to_im + e, interleave_rows(_mm512_sub_ps(_mm512_setzero_ps(), i), r));
  }
}

namespace {

// O[i][j] = sum_k conj(S[i][k]) B[k][j] on an MR x NR tile: per lane, re += (b_re, b_im) . (s_re, s_im)
// and im += (b_re, b_im) . (-s_im, s_re), one vdpbf16ps each.
template <int MR, int NR>
GRASP_BF16_TARGET void scalar_pair_tile(int K, const uint32_t* s_re, const uint32_t* s_im, ptrdiff_t s_i,
                                        ptrdiff_t s_k, const uint32_t* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O,
                                        ptrdiff_t o_i, ptrdiff_t o_j) {
  __m512 re[MR][NR], im[MR][NR];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) re[i][j] = im[i][j] = _mm512_setzero_ps();
  for (int k = 0; k < K; ++k) {
    __m512bh b[NR];
    for (int j = 0; j < NR; ++j) b[j] = (__m512bh)_mm512_load_si512(B + (k * b_k + j * b_j) * kLanes);
    for (int i = 0; i < MR; ++i) {
      const __m512bh pr = (__m512bh)_mm512_set1_epi32(int(s_re[i * s_i + k * s_k]));
      const __m512bh pi = (__m512bh)_mm512_set1_epi32(int(s_im[i * s_i + k * s_k]));
      for (int j = 0; j < NR; ++j) {
        re[i][j] = _mm512_dpbf16_ps(re[i][j], b[j], pr);
        im[i][j] = _mm512_dpbf16_ps(im[i][j], b[j], pi);
      }
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      float* o = O + (i * o_i + j * o_j) * kBlockFloats;
      _mm512_store_ps(o, re[i][j]);
      _mm512_store_ps(o + kLanes, im[i][j]);
    }
}

// O[i][j] (+)= sum_k sum_lanes conj(A[i][k]) B[j][k] on an MR x NR tile: re += (a_re, a_im) . (b_re, b_im),
// im += (a_re, a_im) . (b_im, -b_re) (B's halves swapped, the new high half negated).
template <int MR, int NR>
GRASP_BF16_TARGET void reduce_pair_tile(int K, const uint32_t* A, ptrdiff_t a_i, ptrdiff_t a_k, const uint32_t* B,
                                        ptrdiff_t b_j, ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i,
                                        ptrdiff_t o_j, bool accumulate) {
  const __m512i high_sign = _mm512_set1_epi32(int(0x80000000u));
  __m512 re[MR][NR], im[MR][NR];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) re[i][j] = im[i][j] = _mm512_setzero_ps();
  for (int k = 0; k < K; ++k) {
    __m512bh b[NR], bs[NR];
    for (int j = 0; j < NR; ++j) {
      const __m512i v = _mm512_load_si512(B + (j * b_j + k * b_k) * kLanes);
      b[j] = (__m512bh)v;
      bs[j] = (__m512bh)_mm512_xor_si512(_mm512_rol_epi32(v, 16), high_sign);
    }
    for (int i = 0; i < MR; ++i) {
      const __m512bh a = (__m512bh)_mm512_load_si512(A + (i * a_i + k * a_k) * kLanes);
      for (int j = 0; j < NR; ++j) {
        re[i][j] = _mm512_dpbf16_ps(re[i][j], a, b[j]);
        im[i][j] = _mm512_dpbf16_ps(im[i][j], a, bs[j]);
      }
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      const ptrdiff_t o = i * o_i + j * o_j;
      const float r = _mm512_reduce_add_ps(re[i][j]), m = _mm512_reduce_add_ps(im[i][j]);
      o_re[o] = accumulate ? o_re[o] + r : r;
      o_im[o] = accumulate ? o_im[o] + m : m;
    }
}

// Runs tile<MR, NR>(i, j) over an M x N grid: full MR x NR tiles, then the ragged row and column
// tiles with the largest fitting sizes.
template <int MR, int NR, template <int, int> class Tile, typename Call>
void tiles(int M, int N, Call call) {
  auto cols = [&]<int R>(int i) {
    int j = 0;
    for (; j + NR <= N; j += NR) call(Tile<R, NR>{}, i, j);
    if constexpr (NR > 2)
      if (N - j >= 2) call(Tile<R, 2>{}, i, j), j += 2;
    if (N - j == 1) call(Tile<R, 1>{}, i, j);
  };
  int i = 0;
  for (; i + MR <= M; i += MR) cols.template operator()<MR>(i);
  if constexpr (MR > 3)
    if (M - i >= 3) cols.template operator()<3>(i), i += 3;
  if constexpr (MR > 2)
    if (M - i >= 2) cols.template operator()<2>(i), i += 2;
  if (M - i == 1) cols.template operator()<1>(i);
}

template <int MR, int NR>
struct ScalarPairTile {
  template <typename... A>
  void operator()(A... a) const { scalar_pair_tile<MR, NR>(a...); }
};
template <int MR, int NR>
struct ReducePairTile {
  template <typename... A>
  void operator()(A... a) const { reduce_pair_tile<MR, NR>(a...); }
};

}  // namespace

void scalar_pair_gemm(int M, int N, int K, const uint32_t* s_re, const uint32_t* s_im, ptrdiff_t s_i, ptrdiff_t s_k,
                      const uint32_t* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i, ptrdiff_t o_j) {
  tiles<4, 3, ScalarPairTile>(M, N, [&](auto tile, int i, int j) {
    tile(K, s_re + i * s_i, s_im + i * s_i, s_i, s_k, B + j * b_j * kLanes, b_k, b_j,
         O + (i * o_i + j * o_j) * kBlockFloats, o_i, o_j);
  });
}

void reduce_pair_gemm(int M, int N, int K, const uint32_t* A, ptrdiff_t a_i, ptrdiff_t a_k, const uint32_t* B,
                      ptrdiff_t b_j, ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j,
                      bool accumulate) {
  tiles<3, 3, ReducePairTile>(M, N, [&](auto tile, int i, int j) {
    tile(K, A + i * a_i * kLanes, a_i, a_k, B + j * b_j * kLanes, b_j, b_k, o_re + i * o_i + j * o_j,
         o_im + i * o_i + j * o_j, o_i, o_j, accumulate);
  });
}

}  // namespace grasp::kernels::fft::detail
