// Kernel scratch buffers, borrowed from the block cache shared with tensor storage.
#include "autograd/kernels/scratch.h"

#include <algorithm>

#include "autograd/kernels/block_cache.h"

namespace grasp::kernels {

ScratchBuffer::ScratchBuffer(size_t floats) {
  Block b = acquire_block(std::max<size_t>(floats, 16) * sizeof(float));
  data_ = static_cast<float*>(b.data);
  bytes_ = b.bytes;
}

ScratchBuffer::ScratchBuffer(ScratchBuffer&& other) noexcept : data_(other.data_), bytes_(other.bytes_) {
  other.data_ = nullptr;
  other.bytes_ = 0;
}

ScratchBuffer::~ScratchBuffer() { release_block({data_, bytes_}); }

}  // namespace grasp::kernels
