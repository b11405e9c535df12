// What data-parallel training changes inside ops: where this process's samples sit in the global
// batch (dropout masks) and, for synchronised batch norm, the sum of statistics across processes.
#pragma once
#include <cstddef>
#include <cstdint>
#include <functional>

namespace grasp::ag {

// Sums values[0..n) elementwise over every process of the run, in place (an MPI allreduce).
using SumAcrossProcesses = std::function<void(double* values, size_t n)>;

struct DataParallelContext {
  // Global index of this process's first sample: rank r computes samples [offset, offset + N) of
  // the global batch, and element i of an [N, ...] dropout mask is element offset * (numel / N) + i
  // of the global batch's mask, so masks depend on the global sample index, not on the rank.
  int64_t batch_offset = 0;
  // Set: training-mode batch_norm2d sums its per-channel statistics (forward: count, sum, sum of
  // squares; backward: sum of the gradient and of gradient * x-hat) over the processes through it.
  SumAcrossProcesses sync_batch_norm;
};

// The context ops read (a process-wide value, set by the training loop; default: one process).
const DataParallelContext& data_parallel();

// RAII: sets the context for its lifetime, then restores the previous one.
class DataParallelScope {
 public:
  explicit DataParallelScope(DataParallelContext context);
  ~DataParallelScope();
  DataParallelScope(const DataParallelScope&) = delete;
  DataParallelScope& operator=(const DataParallelScope&) = delete;
  void set_batch_offset(int64_t offset);  // per step: this process's shard of the global batch

 private:
  DataParallelContext previous_;
};

}  // namespace grasp::ag
