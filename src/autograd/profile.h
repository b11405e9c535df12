// Optional time per op (`grasp bench --layers`), off by default: an op's forward time is the time
// since the previous op recorded its node (ops run back to back on the calling thread; allocation
// and the op's own loops included), its backward time the run of its node in backward().
#pragma once
#include <string>
#include <vector>

namespace grasp::ag {

struct OpTime {
  std::string op;  // the engine's op name: "batch_norm2d", "relu", "max_pool2d", ...
  double forward_s = 0, backward_s = 0;
  long calls = 0;  // forward calls
};

void start_op_profile();                // clears the record and starts it
std::vector<OpTime> stop_op_profile();  // stops it; sorted by total time, longest first
// The start of a forward pass: the next op's forward time counts from here.
void op_profile_mark();

namespace detail {
bool op_profiling();
void note_forward(const char* op);
void note_backward(const char* op, double seconds);
}  // namespace detail

}  // namespace grasp::ag
