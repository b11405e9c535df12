// Sums whose bits do not depend on the thread count: fixed blocks, each added in order by one thread,
// the block totals added in order (an OpenMP reduction adds per-thread partials, so 1 and 2 threads
// round differently and a run's numbers would change with the machine).
#pragma once
#include <algorithm>
#include <cstdint>
#include <vector>

namespace grasp::kernels {

// sum over k < n of f(k) in double; f must be safe to call from several threads.
template <typename F>
double fixed_order_sum(int64_t n, F f) {
  constexpr int64_t kBlock = 1 << 15;  // below this a sum stays on one thread
  const int64_t blocks = (n + kBlock - 1) / kBlock;
  auto block_sum = [&](int64_t b) {
    double s = 0;
    for (int64_t k = b * kBlock, end = std::min(n, (b + 1) * kBlock); k < end; ++k) s += f(k);
    return s;
  };
  if (blocks <= 1) return n > 0 ? block_sum(0) : 0.0;
  std::vector<double> part(static_cast<size_t>(blocks));
#pragma omp parallel for schedule(static)
  for (int64_t b = 0; b < blocks; ++b) part[static_cast<size_t>(b)] = block_sum(b);
  double total = 0;
  for (double p : part) total += p;
  return total;
}

}  // namespace grasp::kernels
