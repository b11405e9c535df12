// The equivariant mean teacher (Tarvainen & Valpola 2017, with the grasp maps' transformation law):
// the grasp loss on the labelled images plus consistency between the student on a transformed view
// of each unlabelled crop and the transformed maps of an EMA teacher on the plain crop.
#pragma once
#include <memory>

#include "nn/models/grasp_model.h"
#include "train/hooks.h"
#include "train/objective.h"

namespace grasp::train {

// metrics.csv: the grasp objective's columns plus loss_cons (the consistency term before its weight).
const MetricSchema& mean_teacher_metric_schema();

// After every optimizer step: teacher = decay teacher + (1 - decay) student (nn::ema_update); counts
// the steps (the unlabelled stream's position and the ramp-up read it). The teacher's weights and the
// count are in every checkpoint, so a resume continues exactly.
class TeacherHook : public TrainHook {
 public:
  TeacherHook(nn::Module& student, nn::Module& teacher, float decay);
  std::string name() const override { return "mean_teacher"; }
  void after_step(const StepInfo& info) override;
  nlohmann::json state() const override;
  void load_state(const nlohmann::json& state) override;
  nn::NamedTensors tensors() const override;
  long steps() const { return steps_; }

 private:
  nn::Module& student_;
  nn::Module& teacher_;
  float decay_;
  long steps_ = 0;
};

// The ramp-up of the consistency weight (Laine & Aila 2017): weight x exp(-5 (1 - step / rampup)^2)
// for step < rampup, weight after.
double consistency_ramp(double weight, long step, int rampup_steps);

// train.objective mean_teacher (the semi section). The model the run validates, checkpoints and
// tests is the student: it is the one the optimizer trains, and the teacher (its average) is kept
// in the checkpoints as training state only.
std::unique_ptr<Objective> make_mean_teacher_objective(const TrainConfig& cfg);

}  // namespace grasp::train
