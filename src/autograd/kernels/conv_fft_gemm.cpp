// Complex matrix product over one block of frequency bins (vectorized across bins), for the FFT conv path.
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include "autograd/kernels/conv_fft_detail.h"

namespace grasp::kernels::fft::detail {
namespace {

#if defined(__AVX512F__)

// Register tile of MR x NR complex accumulators (2 * MR * NR zmm registers), looping over k.
template <int MR, int NR, bool Conj>
void micro_tile(int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B, ptrdiff_t b_j, ptrdiff_t b_k,
                float* O, ptrdiff_t o_i, ptrdiff_t o_j, bool accumulate) {
  __m512 re[MR][NR], im[MR][NR];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      const float* o = O + (i * o_i + j * o_j) * kBlockFloats;
      re[i][j] = accumulate ? _mm512_load_ps(o) : _mm512_setzero_ps();
      im[i][j] = accumulate ? _mm512_load_ps(o + kLanes) : _mm512_setzero_ps();
    }
  for (int k = 0; k < K; ++k) {
    __m512 br[NR], bi[NR];
    for (int j = 0; j < NR; ++j) {
      const float* b = B + (j * b_j + k * b_k) * kBlockFloats;
      br[j] = _mm512_load_ps(b);
      bi[j] = _mm512_load_ps(b + kLanes);
    }
    for (int i = 0; i < MR; ++i) {
      const float* a = A + (i * a_i + k * a_k) * kBlockFloats;
      const __m512 ar = _mm512_load_ps(a), ai = _mm512_load_ps(a + kLanes);
      for (int j = 0; j < NR; ++j) {
        // conj(a) * b = (ar br + ai bi) + i (ar bi - ai br);  a * b = (ar br - ai bi) + i (ar bi + ai br)
        re[i][j] = _mm512_fmadd_ps(ar, br[j], re[i][j]);
        im[i][j] = _mm512_fmadd_ps(ar, bi[j], im[i][j]);
        if constexpr (Conj) {
          re[i][j] = _mm512_fmadd_ps(ai, bi[j], re[i][j]);
          im[i][j] = _mm512_fnmadd_ps(ai, br[j], im[i][j]);
        } else {
          re[i][j] = _mm512_fnmadd_ps(ai, bi[j], re[i][j]);
          im[i][j] = _mm512_fmadd_ps(ai, br[j], im[i][j]);
        }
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

#else

// Portable fallback: same tile structure, plain loops over the kLanes bins.
template <int MR, int NR, bool Conj>
void micro_tile(int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B, ptrdiff_t b_j, ptrdiff_t b_k,
                float* O, ptrdiff_t o_i, ptrdiff_t o_j, bool accumulate) {
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      float re[kLanes], im[kLanes];
      float* o = O + (i * o_i + j * o_j) * kBlockFloats;
      for (int l = 0; l < kLanes; ++l) re[l] = accumulate ? o[l] : 0.0f, im[l] = accumulate ? o[kLanes + l] : 0.0f;
      for (int k = 0; k < K; ++k) {
        const float* a = A + (i * a_i + k * a_k) * kBlockFloats;
        const float* b = B + (j * b_j + k * b_k) * kBlockFloats;
        for (int l = 0; l < kLanes; ++l) {
          const float ar = a[l], ai = Conj ? -a[kLanes + l] : a[kLanes + l], br = b[l], bi = b[kLanes + l];
          re[l] += ar * br - ai * bi;
          im[l] += ar * bi + ai * br;
        }
      }
      for (int l = 0; l < kLanes; ++l) o[l] = re[l], o[kLanes + l] = im[l];
    }
}

#endif

constexpr int kMR = 3, kNR = 3;

template <bool Conj>
using TileFn = void (*)(int, const float*, ptrdiff_t, ptrdiff_t, const float*, ptrdiff_t, ptrdiff_t, float*, ptrdiff_t,
                        ptrdiff_t, bool);

// tile_fn<Conj>(mr, nr) for 1 <= mr <= kMR, 1 <= nr <= kNR.
template <bool Conj>
TileFn<Conj> tile_fn(int mr, int nr) {
  static const TileFn<Conj> table[kMR][kNR] = {
      {&micro_tile<1, 1, Conj>, &micro_tile<1, 2, Conj>, &micro_tile<1, 3, Conj>},
      {&micro_tile<2, 1, Conj>, &micro_tile<2, 2, Conj>, &micro_tile<2, 3, Conj>},
      {&micro_tile<3, 1, Conj>, &micro_tile<3, 2, Conj>, &micro_tile<3, 3, Conj>},
  };
  return table[mr - 1][nr - 1];
}

template <bool Conj>
void block_gemm(int M, int N, int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B, ptrdiff_t b_j,
                ptrdiff_t b_k, float* O, ptrdiff_t o_i, ptrdiff_t o_j, bool accumulate) {
  for (int i = 0; i < M; i += kMR) {
    const int mr = M - i < kMR ? M - i : kMR;
    for (int j = 0; j < N; j += kNR) {
      const int nr = N - j < kNR ? N - j : kNR;
      tile_fn<Conj>(mr, nr)(K, A + i * a_i * kBlockFloats, a_i, a_k, B + j * b_j * kBlockFloats, b_j, b_k,
                            O + (i * o_i + j * o_j) * kBlockFloats, o_i, o_j, accumulate);
    }
  }
}

}  // namespace

void complex_block_gemm(int M, int N, int K, bool conj_a, const float* A, ptrdiff_t a_i, ptrdiff_t a_k,
                        const float* B, ptrdiff_t b_j, ptrdiff_t b_k, float* O, ptrdiff_t o_i, ptrdiff_t o_j,
                        bool accumulate) {
  if (conj_a) block_gemm<true>(M, N, K, A, a_i, a_k, B, b_j, b_k, O, o_i, o_j, accumulate);
  else block_gemm<false>(M, N, K, A, a_i, a_k, B, b_j, b_k, O, o_i, o_j, accumulate);
}

}  // namespace grasp::kernels::fft::detail
