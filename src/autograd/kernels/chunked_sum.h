// Sums of long float runs at vector speed with double totals: 16 float lanes over chunks of 256
// values, each chunk's lane sum added in double (a plain `double s += x` loop is one dependent
// add per value: about 4 cycles each, 10x slower than the memory it reads).
#pragma once
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#include <cmath>
#include <cstdint>
#include <utility>

namespace grasp::kernels {

namespace chunked_detail {
constexpr int64_t kLanes = 16, kChunk = 256;

// f(k) for k in [0, n) summed: float lanes within a chunk, double across chunks.
template <typename F>
inline double sum_of(int64_t n, F f) {
  double total = 0.0;
  int64_t k0 = 0;
  for (; k0 + kChunk <= n; k0 += kChunk) {
    float acc[kLanes] = {};
    for (int64_t k = k0; k < k0 + kChunk; k += kLanes)
      for (int64_t j = 0; j < kLanes; ++j) acc[j] += f(k + j);
    float s = 0.f;
    for (int64_t j = 0; j < kLanes; ++j) s += acc[j];
    total += s;
  }
  for (int64_t k = k0; k < n; ++k) total += f(k);
  return total;
}
}  // namespace chunked_detail

// sum p[k], k < n
inline double chunked_sum(const float* p, int64_t n) {
  return chunked_detail::sum_of(n, [p](int64_t k) { return p[k]; });
}

// sum (p[k] - mu)^2, k < n
inline double chunked_squared_deviation(const float* p, int64_t n, float mu) {
  return chunked_detail::sum_of(n, [p, mu](int64_t k) {
    const float d = p[k] - mu;
    return d * d;
  });
}

// A ReLU after a batch norm that computed y = fma(x, scale, shift): its gradient passed where that is > 0.
struct ReluAfter {
  float scale, shift;
};

namespace chunked_detail {
// g[k], or 0 where the ReLU after the batch norm stopped it (masked).
template <bool masked>
inline float gradient_at(const float* g, const float* x, int64_t k, ReluAfter r) {
  if constexpr (masked) return std::fma(x[k], r.scale, r.shift) > 0.f ? g[k] : 0.f;
  return g[k];
}

template <bool masked>
inline std::pair<double, double> sum_and_centred_dot(const float* g, const float* x, int64_t n, float mu, float is,
                                                     ReluAfter r) {
  double sg = 0.0, sgx = 0.0;
  int64_t k0 = 0;
#if defined(__AVX512F__)
  // The loop below in registers (GCC kept its two 16-lane accumulators on the stack: a store and a
  // reload per vector on the loop-carried chain); the same operations per lane, the same bits.
  const __m512 vmu = _mm512_set1_ps(mu), vis = _mm512_set1_ps(is), vsc = _mm512_set1_ps(r.scale),
               vsh = _mm512_set1_ps(r.shift), zero = _mm512_setzero_ps();
  for (; k0 + kChunk <= n; k0 += kChunk) {
    __m512 va = zero, vb = zero;
    for (int64_t k = k0; k < k0 + kChunk; k += kLanes) {
      __m512 gk = _mm512_loadu_ps(g + k);
      const __m512 xk = _mm512_loadu_ps(x + k);
      if constexpr (masked) gk = _mm512_maskz_mov_ps(_mm512_cmp_ps_mask(_mm512_fmadd_ps(xk, vsc, vsh), zero, _CMP_GT_OQ), gk);
      va = _mm512_add_ps(va, gk);
      vb = _mm512_fmadd_ps(gk, _mm512_mul_ps(_mm512_sub_ps(xk, vmu), vis), vb);
    }
    alignas(64) float a[kLanes], b[kLanes];
    _mm512_store_ps(a, va);
    _mm512_store_ps(b, vb);
    float sa = 0.f, sb = 0.f;
    for (int64_t j = 0; j < kLanes; ++j) sa += a[j], sb += b[j];
    sg += sa;
    sgx += sb;
  }
#endif
  for (; k0 + kChunk <= n; k0 += kChunk) {
    float a[kLanes] = {}, b[kLanes] = {};
    for (int64_t k = k0; k < k0 + kChunk; k += kLanes)
      for (int64_t j = 0; j < kLanes; ++j) {
        const float gk = gradient_at<masked>(g, x, k + j, r);
        a[j] += gk;
        b[j] = std::fma(gk, (x[k + j] - mu) * is, b[j]);  // one rounding, masked or not: the same bits
      }
    float sa = 0.f, sb = 0.f;
    for (int64_t j = 0; j < kLanes; ++j) sa += a[j], sb += b[j];
    sg += sa;
    sgx += sb;
  }
  for (int64_t k = k0; k < n; ++k) {
    const float gk = gradient_at<masked>(g, x, k, r);
    sg += gk;
    sgx += static_cast<double>(gk) * ((x[k] - mu) * is);
  }
  return {sg, sgx};
}
}  // namespace chunked_detail

// {sum g[k], sum g[k] * (x[k] - mu) * is}, k < n, in one pass (batch norm's backward). With relu,
// g[k] counts only where fma(x[k], scale, shift) > 0 (a ReLU after the batch norm, its mask
// recomputed from x instead of read from y): the same sums, bit for bit, as of a gradient the
// ReLU's own backward had zeroed there.
inline std::pair<double, double> chunked_sum_and_centred_dot(const float* g, const float* x, int64_t n, float mu,
                                                             float is, const ReluAfter* relu = nullptr) {
  return relu ? chunked_detail::sum_and_centred_dot<true>(g, x, n, mu, is, *relu)
              : chunked_detail::sum_and_centred_dot<false>(g, x, n, mu, is, ReluAfter{1.f, 0.f});
}

}  // namespace grasp::kernels
