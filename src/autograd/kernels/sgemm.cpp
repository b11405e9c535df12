// Register-blocked SGEMM: 8 rows x 48 columns of C in 24 vector accumulators, B streamed from L1.
#include "autograd/kernels/sgemm.h"

#include <algorithm>

#include "autograd/kernels/lane_vec.h"

namespace grasp::kernels {
namespace {

using fft::detail::fmadd;
using fft::detail::load_range;
using fft::detail::loadu;
using fft::detail::splat;
using fft::detail::store_first;
using fft::detail::storeu;
using fft::detail::vec;

constexpr int kMR = 8;       // rows of C per microkernel
constexpr int kNV = 3;       // vectors of 16 columns per microkernel
constexpr int kKC = 128;     // depth per pass: a 128 x 48 strip of B is 24 KB (L1)

// MR x (NV * 16) block of C. Full: all NV vectors are whole; otherwise the last vector holds
// `tail` (1..15) valid columns.
template <int MR, int NV, bool Full>
void micro(int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const float* b, ptrdiff_t ldb, float* c,
           ptrdiff_t ldc, bool accumulate, int tail) {
  auto whole = [&](int v) { return Full || v + 1 < NV; };
  vec acc[MR][NV];
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) {
      const float* ci = c + i * ldc + v * 16;
      acc[i][v] = !accumulate ? splat(0.0f) : whole(v) ? loadu(ci) : load_range(ci, 0, tail);
    }
  for (int p = 0; p < P; ++p) {
    vec bv[NV];
    const float* bp = b + p * ldb;
    for (int v = 0; v < NV; ++v) bv[v] = whole(v) ? loadu(bp + v * 16) : load_range(bp + v * 16, 0, tail);
    const float* ap = a + p * a_p;
    for (int i = 0; i < MR; ++i) {
      const vec av = splat(ap[i * a_i]);
      for (int v = 0; v < NV; ++v) acc[i][v] = fmadd(av, bv[v], acc[i][v]);
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int v = 0; v < NV; ++v) {
      float* ci = c + i * ldc + v * 16;
      if (whole(v)) storeu(ci, acc[i][v]);
      else store_first(ci, acc[i][v], tail);
    }
}

using MicroFn = void (*)(int, const float*, ptrdiff_t, ptrdiff_t, const float*, ptrdiff_t, float*, ptrdiff_t, bool, int);

template <int MR, bool Full>
constexpr MicroFn micro_for(int nv) {
  return nv == 1 ? &micro<MR, 1, Full> : nv == 2 ? &micro<MR, 2, Full> : &micro<MR, 3, Full>;
}

template <bool Full>
MicroFn micro_fn(int mr, int nv) {
  switch (mr) {
    case 1: return micro_for<1, Full>(nv);
    case 2: return micro_for<2, Full>(nv);
    case 3: return micro_for<3, Full>(nv);
    case 4: return micro_for<4, Full>(nv);
    case 5: return micro_for<5, Full>(nv);
    case 6: return micro_for<6, Full>(nv);
    case 7: return micro_for<7, Full>(nv);
    default: return micro_for<8, Full>(nv);
  }
}

}  // namespace

void sgemm(int M, int N, int P, const float* a, ptrdiff_t a_i, ptrdiff_t a_p, const float* b, ptrdiff_t ldb,
           float* c, ptrdiff_t ldc, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  if (P <= 0) {
    if (!accumulate)
      for (int i = 0; i < M; ++i) std::fill(c + i * ldc, c + i * ldc + N, 0.0f);
    return;
  }
  for (int p0 = 0; p0 < P; p0 += kKC) {
    const int kc = std::min(kKC, P - p0);
    const bool acc = accumulate || p0 > 0;
    // Column strips of at most kNV vectors, balanced (64 columns: 2 + 2 vectors, not 3 + 1).
    const int vectors = (N + 15) / 16, strips = (vectors + kNV - 1) / kNV;
    for (int s = 0, j0 = 0; s < strips; ++s) {
      const int nv = vectors / strips + (s < vectors % strips ? 1 : 0);
      const int nj = std::min(16 * nv, N - j0), tail = nj - 16 * (nv - 1);
      for (int i0 = 0; i0 < M; i0 += kMR) {
        const int mr = std::min(kMR, M - i0);
        const MicroFn fn = tail == 16 ? micro_fn<true>(mr, nv) : micro_fn<false>(mr, nv);
        fn(kc, a + i0 * a_i + p0 * a_p, a_i, a_p, b + p0 * ldb + j0, ldb, c + i0 * ldc + j0, ldc, acc, tail);
      }
      j0 += nj;
    }
  }
}

}  // namespace grasp::kernels
