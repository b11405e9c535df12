// The self-training objective: the grasp objective over the dataset with the teacher's pseudo-labels as
// the labels of the unlabelled training images (Dataset::relabel), and an image-weighted grasp loss.
#include "train/self_training_objective.h"

#include <algorithm>
#include <set>

#include "common/check.h"
#include "data/split.h"
#include "eval/pseudo_label.h"
#include "nn/loss.h"
#include "nn/serialize.h"
#include "train/semi_objective.h"

namespace grasp::train {
namespace {

class SelfTrainingObjective : public SemiObjective {
 public:
  explicit SelfTrainingObjective(const TrainConfig& cfg) : SemiObjective(cfg, "self-training") {}

  std::vector<std::string> warnings(const data::Dataset& dataset, const data::Split& split) const override {
    auto w = supervised_->warnings(dataset, split);
    if (pseudo_.empty())
      w.push_back(str_cat("self-training: the teacher ", cfg_.semi.teacher_checkpoint, " found no grasp above semi.confidence ",
                          cfg_.semi.confidence, " on any of the ", asked_, " unlabelled images: this is supervised training"));
    return w;
  }
  std::string describe() override {
    const SemiConfig& m = cfg_.semi;
    return str_cat(supervised_->describe(), "; self-training: ", pseudo_.size(), " of ", asked_,
                   " unlabelled images pseudo-labelled by ", m.teacher_checkpoint, " (", rects_, " rectangles, quality > ",
                   m.confidence, ", at most ", m.pseudo_top_k, " per image), each weighted ", m.pseudo_weight);
  }

  // The dataset with the teacher's grasps as the labels of the split's unlabelled training images.
  std::unique_ptr<data::Dataset> open_data() const override {
    std::unique_ptr<data::Dataset> base = supervised_->open_data();
    const data::Split s = supervised_->split(*base);
    const std::vector<size_t> labelled = supervised_->training_images(*base, s);
    const std::set<size_t> is_labelled(labelled.begin(), labelled.end());
    const auto teacher = [&] {
      try {
        return nn::load_model(cfg_.semi.teacher_checkpoint);
      } catch (const Error& e) {  // e.g. a VQ-VAE: named with the key that gave it
        GRASP_FAIL(cfg_.source, ": key 'semi.teacher_checkpoint': ", e.what());
      }
    }();
    teacher->eval();
    eval::PseudoLabelOptions o;
    o.framing = eval::parse_framing("center", cfg_.data.output_size);  // as grasp predict --crop center reads a frame
    o.detect.detect.peaks.num_peaks = cfg_.semi.pseudo_top_k;
    o.detect.detect.peaks.min_distance = cfg_.semi.pseudo_min_distance;
    o.detect.detect.peaks.threshold_abs = cfg_.semi.confidence;
    const bool reads_depth = teacher->config.input_channels != 3;
    asked_ = 0;
    rects_ = 0;
    pseudo_.clear();
    for (size_t i : s.train) {
      if (is_labelled.count(i)) continue;
      ++asked_;
      const auto images = base->images(i);  // decoded once: the training samples read the same cache
      std::vector<GraspRect> r = eval::pseudo_label_image(*teacher, images->rgb, reads_depth ? images->depth : cv::Mat(), o);
      if (r.empty()) continue;
      rects_ += r.size();
      base->relabel(i, std::move(r));
      pseudo_.insert(i);
    }
    return base;
  }
  std::vector<size_t> more_training_images(const data::Dataset&, const data::Split&) const override {
    return {pseudo_.begin(), pseudo_.end()};
  }

  std::vector<double> loss_denominators(const data::Batch& batch) const override {
    const std::vector<float> w = image_weights(batch);
    const auto d = nn::grasp_loss_denominators(ag::Tensor::from_vector(batch.target_shape(), batch.target), cfg_.loss, &w);
    return {d.quality, d.angle_width};
  }
  BatchLoss batch_loss(const data::Batch& batch, const std::vector<double>* global) override {
    const ag::Tensor x = ag::Tensor::from_vector(batch.input_shape(), batch.input);   // [N, C, S, S]
    const ag::Tensor t = ag::Tensor::from_vector(batch.target_shape(), batch.target);  // [N, 4, S, S]
    const nn::GraspLossDenominators whole = global ? nn::GraspLossDenominators{global->at(0), global->at(1)}
                                                   : nn::GraspLossDenominators{};
    const std::vector<float> w = image_weights(batch);
    nn::GraspLoss l = nn::grasp_loss(student_->forward(x), t, cfg_.loss, global ? &whole : nullptr, &w);
    return {l.total, {l.total.item(), l.pos.item(), l.cos.item(), l.sin.item(), l.width.item()}};
  }

 private:
  // [N]: 1 for a labelled image, semi.pseudo_weight for a pseudo-labelled one.
  std::vector<float> image_weights(const data::Batch& batch) const {
    std::vector<float> w;
    for (size_t i : batch.indices) w.push_back(pseudo_.count(i) ? static_cast<float>(cfg_.semi.pseudo_weight) : 1.0f);
    return w;
  }

  // From open_data (the loop calls it once, before everything else that reads these).
  mutable std::set<size_t> pseudo_;
  mutable size_t asked_ = 0, rects_ = 0;
};

}  // namespace

std::unique_ptr<Objective> make_self_training_objective(const TrainConfig& cfg) {
  return std::make_unique<SelfTrainingObjective>(cfg);
}

}  // namespace grasp::train
