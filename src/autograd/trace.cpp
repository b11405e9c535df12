// The thread-local op trace and the typed attribute accessors of a traced op.
#include "autograd/trace.h"

#include "common/check.h"

namespace grasp::ag {

namespace {
thread_local OpTrace* active_trace = nullptr;

template <typename T>
const T& typed_attr(const TracedOp& op, const std::string& name, const char* kind) {
  const OpAttrValue* v = op.attr(name);
  GRASP_CHECK(v != nullptr, op.op, ": traced op has no attribute '", name, "'");
  const T* p = std::get_if<T>(v);
  GRASP_CHECK(p != nullptr, op.op, ": attribute '", name, "' should be ", kind);
  return *p;
}
}  // namespace

const OpAttrValue* TracedOp::attr(const std::string& name) const {
  for (const auto& [key, value] : attrs)
    if (key == name) return &value;
  return nullptr;
}
int64_t TracedOp::attr_int(const std::string& name) const { return typed_attr<int64_t>(*this, name, "an integer"); }
double TracedOp::attr_real(const std::string& name) const { return typed_attr<double>(*this, name, "a real"); }
const std::vector<int64_t>& TracedOp::attr_ints(const std::string& name) const {
  return typed_attr<std::vector<int64_t>>(*this, name, "integers");
}

OpTrace::OpTrace() : previous_(active_trace) { active_trace = this; }
OpTrace::~OpTrace() { active_trace = previous_; }

TracePause::TracePause() : paused_(active_trace) { active_trace = nullptr; }
TracePause::~TracePause() { active_trace = paused_; }

bool tracing() { return active_trace != nullptr; }

void note_op(const char* op, const Tensor& output, std::vector<Tensor> inputs, OpAttrs attrs) {
  if (!active_trace) return;
  active_trace->ops.push_back(TracedOp{op, std::move(inputs), output, std::move(attrs)});
}

}  // namespace grasp::ag
