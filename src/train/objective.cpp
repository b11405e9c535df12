// Defaults shared by the objectives, and the registry that builds the one train.objective names.
#include "train/objective.h"

#include "common/check.h"
#include "data/open_dataset.h"
#include "nn/info.h"
#include "train/grasp_objective.h"
#include "train/mean_teacher_objective.h"
#include "train/self_training_objective.h"
#include "train/vqvae_objective.h"

namespace grasp::train {

data::DatasetSpec Objective::dataset_spec(const std::string& root) const {
  data::DatasetSpec s;
  s.root = root;
  s.kind = cfg_.data.dataset;
  s.jacquard_depth = cfg_.data.jacquard_depth;
  const bool reads_depth = cfg_.train.objective != ObjectiveKind::kVqvae && cfg_.model.input_channels != 3;  // 3 = RGB only
  s.min_valid_depth = reads_depth ? cfg_.data.min_valid_depth : 0.0;
  return s;
}

std::unique_ptr<data::Dataset> Objective::open_data() const { return data::open_dataset(dataset_spec(cfg_.data.root)); }

data::Split Objective::split(const data::Dataset& dataset) const { return data::make_split(dataset.ids(), cfg_.data.split); }

std::string Objective::reference_protocol() const {
  return cfg_.train.select_on == "test" ? "validation = TEST split" : "";
}

std::vector<double> Objective::loss_denominators(const data::Batch& batch) const {
  return {static_cast<double>(batch.n)};
}

std::string Objective::describe() {
  return str_cat(cfg_.model.arch, " (", nn::num_trainable_parameters(model()), " trainable parameters)");
}

std::unique_ptr<Objective> make_objective(const TrainConfig& cfg) {
  // The registered objectives, by the kind the config resolved (train.objective).
  using Factory = std::unique_ptr<Objective> (*)(const TrainConfig&);
  static const std::vector<std::pair<ObjectiveKind, Factory>> registry = {
      {ObjectiveKind::kGrasp, make_grasp_objective},
      {ObjectiveKind::kVqvae, make_vqvae_objective},
      {ObjectiveKind::kMeanTeacher, make_mean_teacher_objective},
      {ObjectiveKind::kSelfTraining, make_self_training_objective}};
  for (const auto& [kind, make] : registry)
    if (kind == cfg.train.objective) return make(cfg);
  GRASP_FAIL(cfg.source, ": train.objective '", to_string(cfg.train.objective), "' has no registered objective");
}

}  // namespace grasp::train
