// The process-wide data-parallel context read by dropout and batch norm.
#include "autograd/data_parallel.h"

#include <utility>

namespace grasp::ag {

namespace {
DataParallelContext& current() {
  static DataParallelContext context;
  return context;
}
}  // namespace

const DataParallelContext& data_parallel() { return current(); }

DataParallelScope::DataParallelScope(DataParallelContext context) : previous_(std::move(current())) {
  current() = std::move(context);
}

DataParallelScope::~DataParallelScope() { current() = std::move(previous_); }

void DataParallelScope::set_batch_offset(int64_t offset) { current().batch_offset = offset; }

}  // namespace grasp::ag
