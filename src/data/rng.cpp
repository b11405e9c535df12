// numpy-compatible legacy shuffle.
#include "data/rng.h"

namespace grasp::data {

std::vector<size_t> numpy_permutation(size_t n, uint32_t seed) {
  std::vector<size_t> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = i;
  std::mt19937 mt(seed);  // same initialisation as numpy's mt19937_seed / init_genrand
  for (size_t i = n; i-- > 1;) {
    // random_interval(max = i): smallest all-ones mask >= i, redraw while the masked value > i.
    uint64_t mask = i;
    mask |= mask >> 1, mask |= mask >> 2, mask |= mask >> 4, mask |= mask >> 8, mask |= mask >> 16, mask |= mask >> 32;
    uint64_t j;
    if (i <= 0xFFFFFFFFull) {
      do j = static_cast<uint64_t>(mt()) & mask;
      while (j > i);
    } else {
      do j = ((static_cast<uint64_t>(mt()) << 32) | mt()) & mask;
      while (j > i);
    }
    std::swap(v[i], v[j]);
  }
  return v;
}

}  // namespace grasp::data
