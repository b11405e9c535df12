// The base of the objectives that learn from unlabelled images too (mean teacher, self-training): a
// supervised grasp objective on the labelled images that they extend, and to which everything they do
// not change is handed (model, data, split, validation, the final test).
#pragma once
#include <memory>

#include "common/check.h"
#include "nn/models/grasp_model.h"
#include "train/grasp_objective.h"
#include "train/objective.h"

namespace grasp::train {

class SemiObjective : public Objective {
 public:
  const MetricSchema& metrics() const override { return supervised_->metrics(); }
  nn::Module& model() override { return *student_; }
  const nn::ModelConfig& model_config() const override { return supervised_->model_config(); }
  data::SampleOptions sample_options() const override { return supervised_->sample_options(); }
  std::unique_ptr<data::Dataset> open_data() const override { return supervised_->open_data(); }
  data::Split split(const data::Dataset& dataset) const override { return supervised_->split(dataset); }
  std::vector<size_t> training_images(const data::Dataset& dataset, const data::Split& split) const override {
    return supervised_->training_images(dataset, split);
  }
  std::string reference_protocol() const override { return supervised_->reference_protocol(); }
  bool writes_labelled() const override { return true; }  // the labelled images are a part of the training ones
  std::vector<std::string> warnings(const data::Dataset& dataset, const data::Split& split) const override {
    return supervised_->warnings(dataset, split);
  }
  std::vector<double> loss_denominators(const data::Batch& batch) const override {
    return supervised_->loss_denominators(batch);
  }
  Validation validate(const data::Dataset& dataset, const std::vector<size_t>& val) override {
    return supervised_->validate(dataset, val);
  }
  TestReport test(const std::filesystem::path& best, const data::Dataset& dataset, const std::vector<size_t>& test,
                  const std::string& label, const RunFiles& files) override {
    return supervised_->test(best, dataset, test, label, files);
  }

 protected:
  // `what` names the method in errors ("mean teacher", "self-training").
  SemiObjective(const TrainConfig& cfg, const char* what) : Objective(cfg), supervised_(make_grasp_objective(cfg)) {
    student_ = dynamic_cast<nn::GraspModel*>(&supervised_->model());
    GRASP_CHECK(student_ != nullptr, what, ": expected a grasp model, got another module");
  }
  std::unique_ptr<Objective> supervised_;  // the grasp objective on the labelled images
  nn::GraspModel* student_ = nullptr;      // its model: the one trained, validated, checkpointed and tested
};

}  // namespace grasp::train
