// The dropout keep mask as a counter-based hash: drawn once per call, applied (and re-applied) anywhere.
#pragma once
#include <cstdint>
#include <random>

namespace grasp::ag {

// Element i is kept when the top 32 bits of splitmix64(seed + i * golden) fall below
// keep_threshold = (1 - p) * 2^32; kept values are scaled by 1 / (1 - p). Recomputing the mask
// costs about 1 ns per element, so backward passes regenerate it instead of storing it.
struct DropoutMask {
  uint64_t seed = 0;
  uint64_t keep_threshold = 0;
  float scale = 1.f;

  static DropoutMask draw(float p, std::mt19937_64& gen);  // one generator draw
  // y[i] = x[i] * scale if kept, else 0, for i < n. y may equal x (in place). OpenMP-parallel.
  void apply(const float* x, float* y, int64_t n) const;
};

}  // namespace grasp::ag
