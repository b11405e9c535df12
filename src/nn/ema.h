// The mean teacher's weights: an exponential moving average of a student model's (Tarvainen & Valpola 2017).
#pragma once
#include "nn/module.h"

namespace grasp::nn {

// Makes `teacher` a copy of `student` that takes no gradient: the same state dict (parameters and
// buffers), every parameter with requires_grad false. The two must be the same architecture.
void init_teacher(Module& teacher, const Module& student);

// After an optimizer step of the student: teacher = decay * teacher + (1 - decay) * student for each
// parameter (float32, element by element, in a fixed order: the same bits on every rank and for any
// thread count); buffers (batch-norm running statistics, counters) are copied from the student.
// decay in [0, 1]; 0 copies the student, 1 leaves the teacher as it is.
void ema_update(Module& teacher, const Module& student, float decay);

}  // namespace grasp::nn
