// Per-frequency-bin complex channel products of the FFT conv path, vectorized across 16 tiles per lane vector.
#include "autograd/kernels/conv_fft_detail.h"
#include "autograd/kernels/lane_vec.h"

namespace grasp::kernels::fft::detail {
namespace {

// O[i][j] = sum_k op(S[i][k]) * B[k][j] on an MR x NR register tile; S scalar complex, B and O blocks.
template <int MR, int NR, bool Conj>
void scalar_tile(int K, const float* s_re, const float* s_im, ptrdiff_t s_i, ptrdiff_t s_k, const float* B,
                 ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i, ptrdiff_t o_j) {
  vec re[MR][NR], im[MR][NR];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) re[i][j] = im[i][j] = splat(0.0f);
  for (int k = 0; k < K; ++k) {
    vec br[NR], bi[NR];
    for (int j = 0; j < NR; ++j) {
      const float* b = B + (k * b_k + j * b_j) * kBlockFloats;
      br[j] = load(b);
      bi[j] = load(b + kLanes);
    }
    for (int i = 0; i < MR; ++i) {
      const vec sr = splat(s_re[i * s_i + k * s_k]), si = splat(s_im[i * s_i + k * s_k]);
      for (int j = 0; j < NR; ++j) {
        // conj(s) b = (sr br + si bi) + i (sr bi - si br);  s b = (sr br - si bi) + i (sr bi + si br)
        re[i][j] = fmadd(sr, br[j], re[i][j]);
        im[i][j] = fmadd(sr, bi[j], im[i][j]);
        if constexpr (Conj) {
          re[i][j] = fmadd(si, bi[j], re[i][j]);
          im[i][j] = fnmadd(si, br[j], im[i][j]);
        } else {
          re[i][j] = fnmadd(si, bi[j], re[i][j]);
          im[i][j] = fmadd(si, br[j], im[i][j]);
        }
      }
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      float* o = O + (i * o_i + j * o_j) * kBlockFloats;
      store(o, re[i][j]);
      store(o + kLanes, im[i][j]);
    }
}

// O[i][j] (+)= sum_k hsum(conj(A[i][k]) * B[j][k]) on an MR x NR tile; A, B blocks, O scalar complex.
template <int MR, int NR>
void reduce_tile(int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B, ptrdiff_t b_j, ptrdiff_t b_k,
                 float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j, bool accumulate) {
  vec re[MR][NR], im[MR][NR];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) re[i][j] = im[i][j] = splat(0.0f);
  for (int k = 0; k < K; ++k) {
    vec br[NR], bi[NR];
    for (int j = 0; j < NR; ++j) {
      const float* b = B + (j * b_j + k * b_k) * kBlockFloats;
      br[j] = load(b);
      bi[j] = load(b + kLanes);
    }
    for (int i = 0; i < MR; ++i) {
      const float* a = A + (i * a_i + k * a_k) * kBlockFloats;
      const vec ar = load(a), ai = load(a + kLanes);
      for (int j = 0; j < NR; ++j) {
        re[i][j] = fmadd(ar, br[j], fmadd(ai, bi[j], re[i][j]));
        im[i][j] = fmadd(ar, bi[j], fnmadd(ai, br[j], im[i][j]));
      }
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NR; ++j) {
      const ptrdiff_t o = i * o_i + j * o_j;
      const float r = hsum(re[i][j]), m = hsum(im[i][j]);
      o_re[o] = accumulate ? o_re[o] + r : r;
      o_im[o] = accumulate ? o_im[o] + m : m;
    }
}

constexpr int kScalarMR = 3, kScalarNR = 3, kReduceMR = 3, kReduceNR = 3;

template <bool Conj, int MR>
void scalar_rows(int N, int K, const float* s_re, const float* s_im, ptrdiff_t s_i, ptrdiff_t s_k, const float* B,
                 ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i, ptrdiff_t o_j) {
  int j = 0;
  for (; j + kScalarNR <= N; j += kScalarNR)
    scalar_tile<MR, kScalarNR, Conj>(K, s_re, s_im, s_i, s_k, B + j * b_j * kBlockFloats, b_k, b_j,
                                     O + j * o_j * kBlockFloats, o_i, o_j);
  if (N - j == 2)
    scalar_tile<MR, 2, Conj>(K, s_re, s_im, s_i, s_k, B + j * b_j * kBlockFloats, b_k, b_j, O + j * o_j * kBlockFloats,
                             o_i, o_j);
  else if (N - j == 1)
    scalar_tile<MR, 1, Conj>(K, s_re, s_im, s_i, s_k, B + j * b_j * kBlockFloats, b_k, b_j, O + j * o_j * kBlockFloats,
                             o_i, o_j);
}

template <bool Conj>
void scalar_gemm(int M, int N, int K, const float* s_re, const float* s_im, ptrdiff_t s_i, ptrdiff_t s_k,
                 const float* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i, ptrdiff_t o_j) {
  int i = 0;
  for (; i + kScalarMR <= M; i += kScalarMR)
    scalar_rows<Conj, kScalarMR>(N, K, s_re + i * s_i, s_im + i * s_i, s_i, s_k, B, b_k, b_j,
                                 O + i * o_i * kBlockFloats, o_i, o_j);
  if (M - i == 2)
    scalar_rows<Conj, 2>(N, K, s_re + i * s_i, s_im + i * s_i, s_i, s_k, B, b_k, b_j, O + i * o_i * kBlockFloats, o_i,
                         o_j);
  else if (M - i == 1)
    scalar_rows<Conj, 1>(N, K, s_re + i * s_i, s_im + i * s_i, s_i, s_k, B, b_k, b_j, O + i * o_i * kBlockFloats, o_i,
                         o_j);
}

template <int MR>
void reduce_rows(int N, int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B, ptrdiff_t b_j,
                 ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j, bool accumulate) {
  int j = 0;
  for (; j + kReduceNR <= N; j += kReduceNR)
    reduce_tile<MR, kReduceNR>(K, A, a_i, a_k, B + j * b_j * kBlockFloats, b_j, b_k, o_re + j * o_j, o_im + j * o_j,
                               o_i, o_j, accumulate);
  if (N - j == 2)
    reduce_tile<MR, 2>(K, A, a_i, a_k, B + j * b_j * kBlockFloats, b_j, b_k, o_re + j * o_j, o_im + j * o_j, o_i, o_j,
                       accumulate);
  else if (N - j == 1)
    reduce_tile<MR, 1>(K, A, a_i, a_k, B + j * b_j * kBlockFloats, b_j, b_k, o_re + j * o_j, o_im + j * o_j, o_i, o_j,
                       accumulate);
}

}  // namespace

void scalar_block_gemm(int M, int N, int K, bool conj_s, const float* s_re, const float* s_im, ptrdiff_t s_i,
                       ptrdiff_t s_k, const float* B, ptrdiff_t b_k, ptrdiff_t b_j, float* O, ptrdiff_t o_i,
                       ptrdiff_t o_j) {
  if (conj_s) scalar_gemm<true>(M, N, K, s_re, s_im, s_i, s_k, B, b_k, b_j, O, o_i, o_j);
  else scalar_gemm<false>(M, N, K, s_re, s_im, s_i, s_k, B, b_k, b_j, O, o_i, o_j);
}

void reduce_block_gemm(int M, int N, int K, const float* A, ptrdiff_t a_i, ptrdiff_t a_k, const float* B,
                       ptrdiff_t b_j, ptrdiff_t b_k, float* o_re, float* o_im, ptrdiff_t o_i, ptrdiff_t o_j,
                       bool accumulate) {
  int i = 0;
  for (; i + kReduceMR <= M; i += kReduceMR)
    reduce_rows<kReduceMR>(N, K, A + i * a_i * kBlockFloats, a_i, a_k, B, b_j, b_k, o_re + i * o_i, o_im + i * o_i,
                           o_i, o_j, accumulate);
  if (M - i == 2)
    reduce_rows<2>(N, K, A + i * a_i * kBlockFloats, a_i, a_k, B, b_j, b_k, o_re + i * o_i, o_im + i * o_i, o_i, o_j,
                   accumulate);
  else if (M - i == 1)
    reduce_rows<1>(N, K, A + i * a_i * kBlockFloats, a_i, a_k, B, b_j, b_k, o_re + i * o_i, o_im + i * o_i, o_i, o_j,
                   accumulate);
}

}  // namespace grasp::kernels::fft::detail
