// Reusable 64-byte aligned scratch buffers for the conv kernels (large buffers survive between calls).
#pragma once
#include <cstddef>

namespace grasp::kernels {

// A float buffer borrowed from a process-wide pool and returned on destruction. Contents are
// uninitialized. Reusing buffers avoids page-faulting tens of MB of fresh memory on every call.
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

// Bytes currently held idle by the pool (for tests and memory reports).
size_t scratch_pool_idle_bytes();

}  // namespace grasp::kernels
