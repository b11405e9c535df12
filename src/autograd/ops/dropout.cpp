// Inverted dropout; the keep mask is a counter-based hash of (seed, index), recomputed in backward.
#include <cstdint>

#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

constexpr int64_t kParallelMin = 1 << 15;

// splitmix64's output function: a bijective 64-bit mix, good enough for Bernoulli masks and cheap
// enough to recompute (about 1 ns per element), so no mask tensor is stored.
inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

// y[i] = x[i] * scale if element i is kept, else 0. Element i is kept when the top 32 bits of
// mix64(seed + i * golden) fall below keep_threshold = (1 - p) * 2^32.
void apply_mask(const float* x, float* y, int64_t n, uint64_t seed, uint64_t keep_threshold, float scale) {
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t i = 0; i < n; ++i) {
    const uint64_t h = mix64(seed + static_cast<uint64_t>(i) * 0x9e3779b97f4a7c15ULL);
    y[i] = (h >> 32) < keep_threshold ? x[i] * scale : 0.f;
  }
}

}  // namespace

Tensor dropout(const Tensor& x, float p, bool training, std::mt19937_64& gen) {
  GRASP_CHECK(p >= 0.f && p < 1.f, "dropout: probability must be in [0, 1), got ", p);
  if (!training || p == 0.f) return x;
  const uint64_t seed = gen();  // one draw per call: the mask depends on the generator state only
  const uint64_t keep_threshold = static_cast<uint64_t>((1.0 - static_cast<double>(p)) * 4294967296.0);
  const float scale = 1.f / (1.f - p);
  const int64_t n = x.numel();
  Tensor y = Tensor::empty(x.shape());
  apply_mask(x.data(), y.data(), n, seed, keep_threshold, scale);
  return record("dropout", y, {x}, {}, [seed, keep_threshold, scale, n](Node&, const Tensor& g) -> std::vector<Tensor> {
    Tensor gx = Tensor::empty(g.shape());
    apply_mask(g.data(), gx.data(), n, seed, keep_threshold, scale);
    return {gx};
  });
}

}  // namespace grasp::ag
