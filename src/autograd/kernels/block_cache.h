// Process-wide cache of large aligned memory blocks, shared by tensor storage and kernel scratch.
#pragma once
#include <cstddef>
#include <cstdint>

namespace grasp::kernels {

// Why: a training step allocates and frees the same few hundred buffers every step, many of them
// tens of MB. glibc serves those with mmap/munmap, so every step touched fresh pages and the
// kernel's page-fault path cost more than all convolutions together (measured: 57 % of a GI-NNet
// step). Blocks of at least kCachedMinBytes are kept when freed (page-rounded sizes) and handed out
// again for a request that fits, best fit and at most 1/2 larger (measured on a GI-NNet step at
// batch 8: idle + live footprint 1122 MiB peak RSS with 1/2, 1172 MiB with exact-ish 1/8 or 1/32). A repeated workload reaches a steady state with no system
// allocation. Idle blocks beyond the budget (GRASP_STORAGE_CACHE_MB, default 2048) go back to the
// system at once; release_block_cache() returns all of them.
constexpr size_t kCachedMinBytes = size_t{256} << 10;

struct Block {
  void* data = nullptr;
  size_t bytes = 0;  // usable size, >= the request
};

Block acquire_block(size_t bytes);  // 64-byte aligned, uninitialised; throws std::bad_alloc
void release_block(Block block);

struct BlockCacheStats {
  size_t idle_bytes = 0;
  uint64_t hits = 0, misses = 0;
};
BlockCacheStats block_cache_stats();
void release_block_cache();

}  // namespace grasp::kernels
