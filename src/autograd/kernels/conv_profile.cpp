// The convolution kernels' optional call record and the FLOPs each algorithm executes.
#include <atomic>
#include <cmath>
#include <mutex>
#include <vector>

#include "autograd/kernels/conv.h"
#include "autograd/kernels/conv_fft_detail.h"

namespace grasp::kernels {

namespace {
std::atomic<bool> g_on{false};
std::mutex g_mutex;
std::vector<ConvCall> g_calls;
thread_local const void* t_tag = nullptr;
thread_local bool t_transposed = false;
}  // namespace

void start_conv_profile() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_calls.clear();
  g_on = true;
}

std::vector<ConvCall> stop_conv_profile() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_on = false;
  return std::move(g_calls);
}

bool conv_profiling() { return g_on.load(std::memory_order_relaxed); }

void note_conv_call(const ConvCall& call) {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_calls.push_back(call);
  g_calls.back().tag = t_tag;
  g_calls.back().transposed = t_transposed;
}

const void* conv_profile_tag() { return t_tag; }

ConvProfileTag::ConvProfileTag(const void* layer, bool transposed) : previous_(t_tag), previous_transposed_(t_transposed) {
  t_tag = layer;
  t_transposed = transposed;
}
ConvProfileTag::~ConvProfileTag() {
  t_tag = previous_;
  t_transposed = previous_transposed_;
}

double executed_flops(ConvAlgo algo, const ConvGeom& g, bool shared_input) {
  if (algo != ConvAlgo::Fft) return g.flops();  // GEMM (im2col keeps the padding zeros) and direct
  // Real 2-D transforms of n samples (about 2.5 n log2 n FLOPs each) of every input and output tile
  // and of every weight plane, and one complex multiply-add (8 FLOPs) per bin, channel pair and tile.
  const fft::detail::Tiling t = fft::detail::pick_tiling(g, {});
  const double n = double(t.Th) * t.Tw;
  const double lanes = fft::detail::kLanes;
  const double cols = std::ceil(double(g.N) * t.tiles() / lanes) * lanes;
  const double transforms = cols * ((shared_input ? 0 : g.C_in) + g.C_out) + double(g.C_in) * g.C_out;
  return transforms * 2.5 * n * std::log2(std::max(n, 2.0)) + 8.0 * t.bins() * g.C_in * g.C_out * cols;
}

}  // namespace grasp::kernels
