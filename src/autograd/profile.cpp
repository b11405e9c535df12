// The op profile: a map by op name, guarded by a flag the engine reads once per op.
#include "autograd/profile.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <map>
#include <mutex>

namespace grasp::ag {

namespace {
using Clock = std::chrono::steady_clock;
std::atomic<bool> g_on{false};
std::mutex g_mutex;
std::map<std::string, OpTime> g_ops;
Clock::time_point g_last;
}  // namespace

void start_op_profile() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_ops.clear();
  g_last = Clock::now();
  g_on = true;
}

std::vector<OpTime> stop_op_profile() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_on = false;
  std::vector<OpTime> out;
  for (auto& [name, t] : g_ops) out.push_back(t);
  std::sort(out.begin(), out.end(),
            [](const OpTime& a, const OpTime& b) { return a.forward_s + a.backward_s > b.forward_s + b.backward_s; });
  return out;
}

void op_profile_mark() {
  std::lock_guard<std::mutex> lock(g_mutex);
  g_last = Clock::now();
}

namespace detail {

bool op_profiling() { return g_on.load(std::memory_order_relaxed); }

void note_forward(const char* op) {
  std::lock_guard<std::mutex> lock(g_mutex);
  const auto now = Clock::now();
  OpTime& t = g_ops[op];
  t.op = op;
  t.forward_s += std::chrono::duration<double>(now - g_last).count();
  ++t.calls;
  g_last = now;
}

void note_backward(const char* op, double seconds) {
  std::lock_guard<std::mutex> lock(g_mutex);
  OpTime& t = g_ops[op];
  t.op = op;
  t.backward_s += seconds;
}

}  // namespace detail
}  // namespace grasp::ag
