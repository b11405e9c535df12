// Tensor storage: uninitialised 64-byte-aligned float buffers; large ones are recycled through a cache.
#pragma once
#include <cstddef>
#include <cstdint>

namespace grasp::ag {

// One contiguous float buffer. The values are NOT initialised (Tensor::zeros fills them). With the
// environment variable GRASP_POISON_UNINIT=1 every new buffer is filled with NaN instead, so a read
// before a write shows up in tests (CTest sets it).
//
// Why a cache: a training step allocates and frees the same few hundred buffers every step, many of
// them tens of MB. glibc serves those with mmap/munmap, so every step touched fresh pages and the
// kernel's page-fault path cost more than all convolutions together (measured: 57 % of a GI-NNet
// step). Freed buffers of at least kCachedMinBytes are kept, keyed by their page-rounded size, and
// handed out again only for a request of exactly that size. A repeated workload (training steps,
// inference at one size) then reaches a steady state with no system allocation at all, and the
// memory held is, per size, the most buffers of that size ever live at once. A freed buffer that
// would take the cache above its budget (GRASP_STORAGE_CACHE_MB, default 2048) goes back to the
// system; release_storage_cache() empties it.
class Storage {
 public:
  explicit Storage(size_t count);
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  float* data() { return data_; }
  const float* data() const { return data_; }
  size_t size() const { return count_; }

  static constexpr size_t kCachedMinBytes = size_t{256} << 10;

 private:
  float* data_ = nullptr;
  size_t count_ = 0;
  size_t bytes_ = 0;  // rounded size of the block behind data_
};

struct StorageStats {
  size_t live_bytes = 0;       // held by Storage objects now
  size_t peak_live_bytes = 0;  // since start or reset_peak()
  size_t cached_bytes = 0;     // freed blocks kept for reuse
  uint64_t hits = 0, misses = 0;
};
StorageStats storage_stats();
void reset_storage_peak();     // peak_live_bytes = live_bytes
void release_storage_cache();  // returns every cached block to the system

}  // namespace grasp::ag
