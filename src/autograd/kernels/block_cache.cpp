// Best-fit cache of large aligned blocks (see block_cache.h for the policy and why it exists).
#include "autograd/kernels/block_cache.h"

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <map>
#include <mutex>
#include <new>

namespace grasp::kernels {
namespace {

constexpr size_t kAlign = 64;
constexpr size_t kPage = 4096;

size_t cache_budget() {
  const char* v = std::getenv("GRASP_STORAGE_CACHE_MB");
  const long mb = v && *v ? std::strtol(v, nullptr, 10) : 2048;
  return static_cast<size_t>(std::max(0L, mb)) << 20;
}

struct Cache {
  std::mutex mu;
  std::multimap<size_t, void*> idle;  // bytes -> block
  BlockCacheStats stats;
  size_t budget = cache_budget();
};

Cache& cache() {
  static Cache* c = new Cache;  // never destroyed: buffers may be freed during static destruction
  return *c;
}

size_t rounded(size_t bytes) {
  const size_t r = bytes >= kCachedMinBytes ? kPage : kAlign;
  return (std::max<size_t>(bytes, 1) + r - 1) / r * r;
}

}  // namespace

Block acquire_block(size_t bytes) {
  Block b;
  b.bytes = rounded(bytes);
  if (b.bytes >= kCachedMinBytes) {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    auto it = c.idle.lower_bound(b.bytes);
    if (it != c.idle.end() && it->first <= b.bytes + b.bytes / 2) {
      b.data = it->second;
      b.bytes = it->first;
      c.stats.idle_bytes -= it->first;
      c.idle.erase(it);
      ++c.stats.hits;
      return b;
    }
    ++c.stats.misses;
  }
  b.data = std::aligned_alloc(kAlign, b.bytes);
  if (!b.data) throw std::bad_alloc();
  return b;
}

void release_block(Block b) {
  if (!b.data) return;
  if (b.bytes >= kCachedMinBytes) {
    Cache& c = cache();
    std::lock_guard<std::mutex> lock(c.mu);
    if (c.stats.idle_bytes + b.bytes <= c.budget) {
      c.idle.emplace(b.bytes, b.data);
      c.stats.idle_bytes += b.bytes;
      return;
    }
  }
  std::free(b.data);
}

BlockCacheStats block_cache_stats() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  return c.stats;
}

void release_block_cache() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  for (auto& [bytes, data] : c.idle) std::free(data);
  c.idle.clear();
  c.stats.idle_bytes = 0;
}

}  // namespace grasp::kernels
