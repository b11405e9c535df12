// Self-training (Noisy Student's round, Xie et al. 2020): a teacher's confident grasps on the unlabelled
// training images become their labels; the student trains on labelled and pseudo-labelled images alike,
// each pseudo-labelled one weighted by semi.pseudo_weight in the grasp loss.
#pragma once
#include <memory>

#include "train/objective.h"

namespace grasp::train {

// train.objective self_training (the semi section's teacher_checkpoint, confidence, pseudo_top_k,
// pseudo_weight). The teacher runs once when the data opens (again, identically, on --resume).
std::unique_ptr<Objective> make_self_training_objective(const TrainConfig& cfg);

}  // namespace grasp::train
