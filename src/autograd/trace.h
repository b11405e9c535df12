// Op trace: while an OpTrace is alive in a thread, every op notes its name, operands, output and attributes there.
#pragma once
#include <cstdint>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "autograd/tensor.h"

namespace grasp::ag {

// An attribute of a traced op: an integer, a real or integers.
using OpAttrValue = std::variant<int64_t, double, std::vector<int64_t>>;
using OpAttrs = std::vector<std::pair<std::string, OpAttrValue>>;

struct TracedOp {
  std::string op;              // the engine's op name: "conv2d", "add", "batch_norm2d", ...
  std::vector<Tensor> inputs;  // operands in the op's order (undefined where optional and absent),
                               // also those the backward does not need (batch norm's statistics)
  Tensor output;
  OpAttrs attrs;

  const OpAttrValue* attr(const std::string& name) const;
  int64_t attr_int(const std::string& name) const;  // throws naming the op when absent or not an integer
  double attr_real(const std::string& name) const;
  const std::vector<int64_t>& attr_ints(const std::string& name) const;
};

// Records the ops run in this thread while alive (nesting: the innermost trace records). Ops also
// note the detached copies they keep for backward; an exporter keeps what the outputs depend on. The trace
// holds every operand and output, so use it on an eval forward, not in training. Ops that return an
// operand unchanged (eval-mode dropout) note nothing: their output is that operand.
class OpTrace {
 public:
  OpTrace();
  ~OpTrace();
  OpTrace(const OpTrace&) = delete;
  OpTrace& operator=(const OpTrace&) = delete;
  std::vector<TracedOp> ops;

 private:
  OpTrace* previous_;
};

// RAII: no op is traced in this thread while alive (an op made of other ops notes itself only).
class TracePause {
 public:
  TracePause();
  ~TracePause();
  TracePause(const TracePause&) = delete;
  TracePause& operator=(const TracePause&) = delete;

 private:
  OpTrace* paused_;
};

// True while an OpTrace is alive in this thread (ops test it before building their attributes).
bool tracing();
// Appends an op to the active trace; does nothing when none is active.
void note_op(const char* op, const Tensor& output, std::vector<Tensor> inputs, OpAttrs attrs = {});

}  // namespace grasp::ag
