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

// Both modules' parameters and buffers, pairwise, checked to be the same architecture.
struct Paired {
  NamedTensors tp, sp, tb, sb;
  Paired(Module& teacher, const Module& student)
      : tp(teacher.named_parameters()), sp(student.named_parameters()), tb(teacher.named_buffers()),
        sb(student.named_buffers()) {
    check_same(tp, sp, "parameters");
    check_same(tb, sb, "buffers");
  }
};

}  // namespace

void init_teacher(Module& teacher, const Module& student) {
  Paired m(teacher, student);
  for (size_t i = 0; i < m.tp.size(); ++i) {
    m.tp[i].second.copy_(m.sp[i].second);
    m.tp[i].second.set_requires_grad(false);
  }
  for (size_t i = 0; i < m.tb.size(); ++i) m.tb[i].second.copy_(m.sb[i].second);
}

void ema_update(Module& teacher, const Module& student, float decay) {
  GRASP_CHECK(decay >= 0 && decay <= 1, "ema: expected a decay in [0, 1], got ", decay);
  Paired m(teacher, student);
  const float keep = decay, take = 1.0f - decay;
  for (size_t i = 0; i < m.tp.size(); ++i) {
    float* t = m.tp[i].second.data();
    const float* s = m.sp[i].second.data();
    for (int64_t j = 0, n = m.tp[i].second.numel(); j < n; ++j) t[j] = keep * t[j] + take * s[j];
  }
  for (size_t i = 0; i < m.tb.size(); ++i) m.tb[i].second.copy_(m.sb[i].second);
}

}  // namespace grasp::nn
