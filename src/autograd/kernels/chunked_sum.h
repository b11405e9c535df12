// Sums of long float runs at vector speed with double totals: 16 float lanes over chunks of 256
// values, each chunk's lane sum added in double (a plain `double s += x` loop is one dependent
// add per value: about 4 cycles each, 10x slower than the memory it reads).
#pragma once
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

// {sum g[k], sum g[k] * (x[k] - mu) * is}, k < n, in one pass (batch norm's backward)
inline std::pair<double, double> chunked_sum_and_centred_dot(const float* g, const float* x, int64_t n, float mu,
                                                             float is) {
  using chunked_detail::kChunk;
  using chunked_detail::kLanes;
  double sg = 0.0, sgx = 0.0;
  int64_t k0 = 0;
  for (; k0 + kChunk <= n; k0 += kChunk) {
    float a[kLanes] = {}, b[kLanes] = {};
    for (int64_t k = k0; k < k0 + kChunk; k += kLanes)
      for (int64_t j = 0; j < kLanes; ++j) {
        a[j] += g[k + j];
        b[j] += g[k + j] * ((x[k + j] - mu) * is);
      }
    float sa = 0.f, sb = 0.f;
    for (int64_t j = 0; j < kLanes; ++j) sa += a[j], sb += b[j];
    sg += sa;
    sgx += sb;
  }
  for (int64_t k = k0; k < n; ++k) {
    sg += g[k];
    sgx += g[k] * ((x[k] - mu) * is);
  }
  return {sg, sgx};
}

}  // namespace grasp::kernels
