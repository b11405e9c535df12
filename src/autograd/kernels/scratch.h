// Reusable 64-byte aligned scratch buffers for the conv kernels (from the block cache, block_cache.h).
#pragma once
#include <cstddef>

namespace grasp::kernels {

// A float buffer borrowed from the process-wide block cache and returned on destruction. Contents
// are uninitialized.
class ScratchBuffer {
 public:
  explicit ScratchBuffer(size_t floats);
  ~ScratchBuffer();
  ScratchBuffer(ScratchBuffer&& other) noexcept;
  ScratchBuffer(const ScratchBuffer&) = delete;
  ScratchBuffer& operator=(const ScratchBuffer&) = delete;
  ScratchBuffer& operator=(ScratchBuffer&&) = delete;
  float* get() const { return data_; }
  float& operator[](size_t i) const { return data_[i]; }

 private:
  float* data_ = nullptr;
  size_t bytes_ = 0;
};

}  // namespace grasp::kernels
