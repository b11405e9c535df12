// Size-keyed cache of large tensor buffers (see storage.h for the policy and why it exists).
#include "autograd/storage.h"

#include <cmath>
#include <cstdlib>
#include <limits>
#include <map>
#include <mutex>
#include <new>

namespace grasp::ag {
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
  std::multimap<size_t, void*> free_blocks;  // bytes -> block
  StorageStats stats;
  size_t budget = cache_budget();
};

Cache& cache() {
  static Cache* c = new Cache;  // never destroyed: tensors may outlive static destruction order
  return *c;
}

bool poison_enabled() {
  static const bool on = [] {
    const char* v = std::getenv("GRASP_POISON_UNINIT");
    return v && *v && *v != '0';
  }();
  return on;
}

size_t rounded_bytes(size_t count) {
  const size_t b = std::max<size_t>(count, 1) * sizeof(float);
  const size_t r = b >= Storage::kCachedMinBytes ? kPage : kAlign;
  return (b + r - 1) / r * r;
}

void* system_alloc(size_t bytes) {
  void* p = std::aligned_alloc(kAlign, bytes);
  if (!p) throw std::bad_alloc();
  return p;
}

// Frees cached blocks, largest first, until at least `bytes` are released or the cache is empty.
void evict_locked(Cache& c, size_t bytes) {
  size_t released = 0;
  while (released < bytes && !c.free_blocks.empty()) {
    auto it = std::prev(c.free_blocks.end());
    released += it->first;
    c.stats.cached_bytes -= it->first;
    std::free(it->second);
    c.free_blocks.erase(it);
  }
}

}  // namespace

Storage::Storage(size_t count) : count_(count), bytes_(rounded_bytes(count)) {
  Cache& c = cache();
  void* block = nullptr;
  if (bytes_ >= kCachedMinBytes) {
    std::lock_guard<std::mutex> lock(c.mu);
    auto it = c.free_blocks.find(bytes_);
    if (it != c.free_blocks.end()) {
      block = it->second;
      c.stats.cached_bytes -= bytes_;
      c.free_blocks.erase(it);
      ++c.stats.hits;
    } else {
      ++c.stats.misses;
    }
  }
  if (!block) block = system_alloc(bytes_);
  data_ = static_cast<float*>(block);
  {
    std::lock_guard<std::mutex> lock(c.mu);
    c.stats.live_bytes += bytes_;
    c.stats.peak_live_bytes = std::max(c.stats.peak_live_bytes, c.stats.live_bytes);
  }
  if (poison_enabled())
    for (size_t i = 0; i < count_; ++i) data_[i] = std::numeric_limits<float>::quiet_NaN();
}

Storage::~Storage() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  c.stats.live_bytes -= bytes_;
  if (bytes_ >= kCachedMinBytes && c.stats.cached_bytes + bytes_ <= c.budget) {
    c.free_blocks.emplace(bytes_, data_);
    c.stats.cached_bytes += bytes_;
  } else {
    std::free(data_);
  }
}

StorageStats storage_stats() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  return c.stats;
}

void reset_storage_peak() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  c.stats.peak_live_bytes = c.stats.live_bytes;
}

void release_storage_cache() {
  Cache& c = cache();
  std::lock_guard<std::mutex> lock(c.mu);
  evict_locked(c, std::numeric_limits<size_t>::max());
}

}  // namespace grasp::ag
