// Mean-teacher weights: the copy and the exponential moving average update.
#include "nn/ema.h"

#include "common/check.h"

namespace grasp::nn {

namespace {

// The two modules' tensors of one kind, pairwise, checked to be the same architecture.
void check_same(const NamedTensors& t, const NamedTensors& s, const char* what) {
  GRASP_CHECK(t.size() == s.size(), "ema: the teacher has ", t.size(), " ", what, ", the student ", s.size(),
              " (expected the same architecture)");
  for (size_t i = 0; i < t.size(); ++i)
    GRASP_CHECK(t[i].first == s[i].first && t[i].second.shape() == s[i].second.shape(), "ema: teacher ", what, " '",
                t[i].first, "' does not match the student's '", s[i].first, "'");
}

}  // namespace

void init_teacher(Module& teacher, const Module& student) {
  NamedTensors tp = teacher.named_parameters();
  const NamedTensors sp = student.named_parameters();
  NamedTensors tb = teacher.named_buffers();
  const NamedTensors sb = student.named_buffers();
  check_same(tp, sp, "parameters");
  check_same(tb, sb, "buffers");
  for (size_t i = 0; i < tp.size(); ++i) {
    Tensor p = tp[i].second;
    p.copy_(sp[i].second);
    p.set_requires_grad(false);
  }
  for (size_t i = 0; i < tb.size(); ++i) tb[i].second.copy_(sb[i].second);
}

void ema_update(Module& teacher, const Module& student, float decay) {
  GRASP_CHECK(decay >= 0 && decay <= 1, "ema: expected a decay in [0, 1], got ", decay);
  NamedTensors tp = teacher.named_parameters();
  const NamedTensors sp = student.named_parameters();
  NamedTensors tb = teacher.named_buffers();
  const NamedTensors sb = student.named_buffers();
  check_same(tp, sp, "parameters");
  check_same(tb, sb, "buffers");
  const float keep = decay, take = 1.0f - decay;
  for (size_t i = 0; i < tp.size(); ++i) {
    float* t = tp[i].second.data();
    const float* s = sp[i].second.data();
    for (int64_t j = 0, n = tp[i].second.numel(); j < n; ++j) t[j] = keep * t[j] + take * s[j];
  }
  for (size_t i = 0; i < tb.size(); ++i) tb[i].second.copy_(sb[i].second);
}

}  // namespace grasp::nn
