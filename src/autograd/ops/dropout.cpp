// Inverted dropout; the keep mask is a counter-based hash of (seed, index), recomputed in backward.
#include "autograd/ops/dropout_mask.h"

#include <algorithm>

#include "autograd/data_parallel.h"
#include "autograd/node.h"
#include "autograd/ops.h"
#include "common/check.h"

namespace grasp::ag {

namespace {

constexpr int64_t kParallelMin = 1 << 15;

// splitmix64's output function: a bijective 64-bit mix, good enough for Bernoulli masks.
inline uint64_t mix64(uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

constexpr uint64_t kGolden = 0x9e3779b97f4a7c15ULL;

// Element i of a mask whose element 0 hashes from s is kept (threshold t): the one definition
// apply and write_bits share.
inline bool kept(uint64_t s, uint64_t t, uint64_t i) { return (mix64(s + i * kGolden) >> 32) < t; }

}  // namespace

DropoutMask DropoutMask::draw(float p, std::mt19937_64& gen, const Tensor& x) {
  DropoutMask m;
  m.seed = gen();
  const int64_t offset = data_parallel().batch_offset;
  if (offset > 0 && x.dim() > 0 && x.size(0) > 0) m.first = static_cast<uint64_t>(offset * (x.numel() / x.size(0)));
  m.keep_threshold = static_cast<uint64_t>((1.0 - static_cast<double>(p)) * 4294967296.0);
  m.scale = 1.f / (1.f - p);
  return m;
}

void DropoutMask::apply(const float* x, float* y, int64_t n) const {
  const uint64_t s = seed + first * kGolden, t = keep_threshold;
  const float k = scale;
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t i = 0; i < n; ++i) y[i] = kept(s, t, static_cast<uint64_t>(i)) ? x[i] * k : 0.f;
}

void DropoutMask::write_bits(uint8_t* plane, int64_t n) const {
  const uint64_t s = seed + first * kGolden, t = keep_threshold;
  const int64_t bytes = (n + 7) / 8;
#pragma omp parallel for if (n > kParallelMin) schedule(static)
  for (int64_t b = 0; b < bytes; ++b) {
    unsigned bits = 0;
    for (int j = 0; j < 8; ++j) bits |= unsigned(kept(s, t, static_cast<uint64_t>(b * 8 + j))) << j;
    const int64_t valid = std::min<int64_t>(8, n - b * 8);
    plane[b] = static_cast<uint8_t>(bits & ((1u << valid) - 1u));
  }
}

Tensor dropout(const Tensor& x, float p, bool training, std::mt19937_64& gen) {
  GRASP_CHECK(p >= 0.f && p < 1.f, "dropout: probability must be in [0, 1), got ", p);
  if (!training || p == 0.f) return x;
  const DropoutMask mask = DropoutMask::draw(p, gen, x);
  const int64_t n = x.numel();
  Tensor y = Tensor::empty(x.shape());
  mask.apply(x.data(), y.data(), n);
  return record("dropout", y, {x}, {}, [mask, n](Node&, const Tensor& g) -> std::vector<Tensor> {
    Tensor gx = Tensor::empty(g.shape());
    mask.apply(g.data(), gx.data(), n);
    return {gx};
  });
}

}  // namespace grasp::ag
