// Tensor storage: uninitialised 64-byte-aligned float buffers from the block cache (kernels/block_cache.h).
#pragma once
#include <cstddef>
#include <cstdint>

namespace grasp::ag {

// One contiguous float buffer. The values are NOT initialised (Tensor::zeros fills them). With the
// environment variable GRASP_POISON_UNINIT=1 every new buffer is filled with NaN instead, so a read
// before a write shows up in tests (CTest sets it). Large buffers are recycled through the block
// cache shared with the conv kernels' scratch, so repeated training steps allocate nothing new.
class Storage {
 public:
  explicit Storage(size_t count);
  ~Storage();
  Storage(const Storage&) = delete;
  Storage& operator=(const Storage&) = delete;

  float* data() { return data_; }
  const float* data() const { return data_; }
  size_t size() const { return count_; }

 private:
  float* data_ = nullptr;
  size_t count_ = 0;
  size_t bytes_ = 0;  // size of the block behind data_
};

struct StorageStats {
  size_t live_bytes = 0;       // held by Storage objects now
  size_t peak_live_bytes = 0;  // since start or reset_storage_peak()
};
StorageStats storage_stats();
void reset_storage_peak();  // peak_live_bytes = live_bytes

}  // namespace grasp::ag
