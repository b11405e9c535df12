// Tensor storage on the shared block cache, with live / peak byte accounting.
#include "autograd/storage.h"

#include <algorithm>
#include <cstdlib>
#include <limits>
#include <mutex>

#include "autograd/kernels/block_cache.h"

namespace grasp::ag {
namespace {

std::mutex g_mu;
StorageStats g_stats;

bool poison_enabled() {
  static const bool on = [] {
    const char* v = std::getenv("GRASP_POISON_UNINIT");
    return v && *v && *v != '0';
  }();
  return on;
}

}  // namespace

Storage::Storage(size_t count) : count_(count) {
  const kernels::Block b = kernels::acquire_block(std::max<size_t>(count, 1) * sizeof(float));
  data_ = static_cast<float*>(b.data);
  bytes_ = b.bytes;
  {
    std::lock_guard<std::mutex> lock(g_mu);
    g_stats.live_bytes += bytes_;
    g_stats.peak_live_bytes = std::max(g_stats.peak_live_bytes, g_stats.live_bytes);
  }
  if (poison_enabled()) std::fill(data_, data_ + count_, std::numeric_limits<float>::quiet_NaN());
}

Storage::~Storage() {
  {
    std::lock_guard<std::mutex> lock(g_mu);
    g_stats.live_bytes -= bytes_;
  }
  kernels::release_block({data_, bytes_});
}

StorageStats storage_stats() {
  std::lock_guard<std::mutex> lock(g_mu);
  return g_stats;
}

void reset_storage_peak() {
  std::lock_guard<std::mutex> lock(g_mu);
  g_stats.peak_live_bytes = g_stats.live_bytes;
}

}  // namespace grasp::ag
