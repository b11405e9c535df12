// Process-wide pool of aligned scratch buffers with a cap on the idle bytes it keeps.
#include "autograd/kernels/scratch.h"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <utility>
#include <vector>

#include "common/check.h"

namespace grasp::kernels {
namespace {

// Idle buffers beyond this total are freed (largest last kept, oldest freed first).
constexpr size_t kMaxIdleBytes = size_t(128) << 20;

struct Pool {
  std::mutex mu;
  std::vector<std::pair<float*, size_t>> idle;  // (buffer, bytes), oldest first
  size_t idle_bytes = 0;
};

Pool& pool() {
  static Pool* p = new Pool;  // never destroyed: kernels may run during static destruction
  return *p;
}

size_t round_bytes(size_t floats) { return (std::max<size_t>(floats, 16) * sizeof(float) + 4095) / 4096 * 4096; }

}  // namespace

ScratchBuffer::ScratchBuffer(size_t floats) : bytes_(round_bytes(floats)) {
  Pool& p = pool();
  {
    std::lock_guard<std::mutex> lock(p.mu);
    // Smallest idle buffer that fits and is not more than twice as large as needed.
    size_t best = p.idle.size();
    for (size_t i = 0; i < p.idle.size(); ++i) {
      const size_t b = p.idle[i].second;
      if (b >= bytes_ && b <= 2 * bytes_ && (best == p.idle.size() || b < p.idle[best].second)) best = i;
    }
    if (best != p.idle.size()) {
      data_ = p.idle[best].first;
      bytes_ = p.idle[best].second;
      p.idle_bytes -= bytes_;
      p.idle.erase(p.idle.begin() + ptrdiff_t(best));
      return;
    }
  }
  data_ = static_cast<float*>(std::aligned_alloc(64, bytes_));
  GRASP_CHECK(data_ != nullptr, "conv scratch: out of memory allocating ", bytes_, " bytes");
}

ScratchBuffer::ScratchBuffer(ScratchBuffer&& other) noexcept : data_(other.data_), bytes_(other.bytes_) {
  other.data_ = nullptr;
  other.bytes_ = 0;
}

ScratchBuffer::~ScratchBuffer() {
  if (!data_) return;
  Pool& p = pool();
  std::vector<float*> to_free;
  {
    std::lock_guard<std::mutex> lock(p.mu);
    p.idle.emplace_back(data_, bytes_);
    p.idle_bytes += bytes_;
    while (p.idle_bytes > kMaxIdleBytes && !p.idle.empty()) {
      to_free.push_back(p.idle.front().first);
      p.idle_bytes -= p.idle.front().second;
      p.idle.erase(p.idle.begin());
    }
  }
  for (float* f : to_free) std::free(f);
}

size_t scratch_pool_idle_bytes() {
  Pool& p = pool();
  std::lock_guard<std::mutex> lock(p.mu);
  return p.idle_bytes;
}

}  // namespace grasp::kernels
