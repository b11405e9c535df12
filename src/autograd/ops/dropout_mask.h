// The dropout keep mask as a counter-based hash: drawn once per call, applied (and re-applied) anywhere.
#pragma once
#include <cstdint>
#include <random>

#include "autograd/tensor.h"

namespace grasp::ag {

// Element i is kept when the top 32 bits of splitmix64(seed + (first + i) * golden) fall below
// keep_threshold = (1 - p) * 2^32; kept values are scaled by 1 / (1 - p). Recomputing the mask
// costs about 1 ns per element, so backward passes regenerate it instead of storing it.
struct DropoutMask {
  uint64_t seed = 0;
  uint64_t keep_threshold = 0;
  float scale = 1.f;
  uint64_t first = 0;  // global index of element 0 (data-parallel shards: autograd/data_parallel.h)

  // One generator draw, for x [N, ...]: `first` from data_parallel().batch_offset.
  static DropoutMask draw(float p, std::mt19937_64& gen, const Tensor& x);
  // y[i] = x[i] * scale if kept, else 0, for i < n. y may equal x (in place). OpenMP-parallel.
  void apply(const float* x, float* y, int64_t n) const;
  // The keep mask of elements 0 .. n-1 as bits: bit i % 8 of plane[i / 8] set when element i is
  // kept (kernels::InputDropout's layout); the bits of the last byte past n are clear. OpenMP-parallel.
  void write_bits(uint8_t* plane, int64_t n) const;
};

}  // namespace grasp::ag
