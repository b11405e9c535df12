// Seeded, portable random numbers for the data pipeline (same draws on every platform and thread).
#pragma once
#include <cstdint>
#include <random>
#include <vector>

namespace grasp::data {

// SplitMix64 finaliser: a well-mixed 64-bit function of x.
inline uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// Combines seeds order-sensitively: mix_seeds(a, b) != mix_seeds(b, a).
inline uint64_t mix_seeds(uint64_t a, uint64_t b) { return splitmix64(splitmix64(a) ^ (b + 0x632BE59BD9B4E019ull)); }
inline uint64_t mix_seeds(uint64_t a, uint64_t b, uint64_t c) { return mix_seeds(mix_seeds(a, b), c); }

// mt19937_64 with distribution code of our own (std:: distributions differ between libraries).
class Rng {
 public:
  explicit Rng(uint64_t seed) : engine_(seed) {}
  uint64_t bits() { return engine_(); }
  double uniform() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }  // [0, 1)
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }   // [lo, hi)
  // Uniform integer in [lo, hi] (inclusive), without modulo bias.
  int64_t uniform_int(int64_t lo, int64_t hi) {
    const uint64_t span = static_cast<uint64_t>(hi - lo) + 1;
    if (span == 0) return static_cast<int64_t>(engine_());
    const uint64_t limit = UINT64_MAX - UINT64_MAX % span;
    uint64_t v;
    do v = engine_();
    while (v >= limit);
    return lo + static_cast<int64_t>(v % span);
  }
  bool bernoulli(double p) { return uniform() < p; }

 private:
  std::mt19937_64 engine_;
};

// numpy's legacy np.random.seed(seed); np.random.shuffle(list(range(n))) — the permutation the
// reference uses for --ds-shuffle (MT19937 init_genrand, Fisher-Yates from the end with masked
// rejection sampling of 32-bit draws).
std::vector<size_t> numpy_permutation(size_t n, uint32_t seed);

}  // namespace grasp::data
