// OpenMP's thread count for one scope (a training run, a Python call), put back when it ends.
#pragma once
#include <omp.h>

namespace grasp {

// threads <= 0: leaves the count as it is. The count is the calling thread's (OpenMP's nthreads-var),
// so another thread's parallel regions are not affected.
class ScopedThreads {
 public:
  explicit ScopedThreads(int threads) : before_(omp_get_max_threads()), active_(threads > 0) {
    if (active_) omp_set_num_threads(threads);
  }
  ~ScopedThreads() {
    if (active_) omp_set_num_threads(before_);
  }
  ScopedThreads(const ScopedThreads&) = delete;
  ScopedThreads& operator=(const ScopedThreads&) = delete;

 private:
  int before_;
  bool active_;
};

}  // namespace grasp
