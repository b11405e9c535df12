// The mean teacher: supervised grasp loss + w(t) x consistency with the EMA teacher on unlabelled crops.
#include "train/mean_teacher_objective.h"

#include <algorithm>
#include <cmath>

#include "autograd/data_parallel.h"
#include "autograd/grad_mode.h"
#include "autograd/ops.h"
#include "common/check.h"
#include "data/map_transform.h"
#include "data/rng.h"
#include "data/sample.h"
#include "nn/ema.h"
#include "nn/loss.h"
#include "train/grasp_objective.h"
#include "train/semi_objective.h"

namespace grasp::train {

const MetricSchema& mean_teacher_metric_schema() {
  static const MetricSchema schema = [] {
    MetricSchema s = grasp_metric_schema();
    s.train.push_back({"loss_cons", "consistency", 0, {230, 130, 20}});
    return s;
  }();
  return schema;
}

TeacherHook::TeacherHook(nn::Module& student, nn::Module& teacher, float decay)
    : student_(student), teacher_(teacher), decay_(decay) {}

void TeacherHook::after_step(const StepInfo& info) {
  if (info.applied) nn::ema_update(teacher_, student_, decay_);
  ++steps_;
}

nlohmann::json TeacherHook::state() const { return {{"steps", steps_}}; }

void TeacherHook::load_state(const nlohmann::json& state) { steps_ = state.at("steps").get<long>(); }

nn::NamedTensors TeacherHook::tensors() const { return teacher_.state_dict(); }

double consistency_ramp(double weight, long step, int rampup_steps) {
  if (step >= rampup_steps) return weight;
  const double t = 1.0 - static_cast<double>(step) / rampup_steps;
  return weight * std::exp(-5.0 * t * t);
}

namespace {

// A random similarity transform and photometric jitter, from the semi section.
struct StrongView {
  data::PlaneTransform plane;
  double brightness = 0, contrast = 1;
};

StrongView draw_view(const SemiConfig& m, uint64_t seed) {
  data::Rng rng(seed);
  StrongView v;
  v.plane.rotation = rng.uniform(-m.rotate_deg, m.rotate_deg) * M_PI / 180.0;
  v.plane.scale = rng.uniform(m.scale_min, m.scale_max);
  v.plane.shift_r = static_cast<double>(rng.uniform_int(-m.translate_px, m.translate_px));
  v.plane.shift_c = static_cast<double>(rng.uniform_int(-m.translate_px, m.translate_px));
  v.plane.flip = m.flip && rng.uniform() < 0.5;
  v.brightness = rng.uniform(-m.brightness, m.brightness);
  v.contrast = rng.uniform(1.0 - m.contrast, 1.0 + m.contrast);
  return v;
}

class MeanTeacherObjective : public SemiObjective {
 public:
  explicit MeanTeacherObjective(const TrainConfig& cfg) : SemiObjective(cfg, "mean teacher") {
    // The teacher's own initialisation draws nothing from the run's generator: the student's
    // training sees the random numbers a supervised run would.
    const std::mt19937_64 saved = nn::generator();
    teacher_ = make_grasp_model(cfg);
    nn::generator() = saved;
    nn::init_teacher(*teacher_, *student_);
    hook_ = std::make_shared<TeacherHook>(*student_, *teacher_, static_cast<float>(cfg.semi.ema_decay));
  }

  const MetricSchema& metrics() const override { return mean_teacher_metric_schema(); }
  std::string describe() override {
    const SemiConfig& m = cfg_.semi;
    return str_cat(supervised_->describe(), "; mean teacher: EMA ", m.ema_decay, ", consistency weight ",
                   m.consistency_weight, " (ramp-up ", m.rampup_steps, " steps), ", m.unlabelled_batch,
                   " unlabelled crops per step from ", pool_.size(), " images, confidence ", m.confidence);
  }
  std::vector<std::shared_ptr<TrainHook>> hooks() override { return {hook_}; }

  // The unlabelled pool: the split's training images that are neither labelled nor validation.
  // Data-parallel: rank r takes crops [r u / R, (r + 1) u / R) of each step's u unlabelled crops.
  void prepare(const data::Dataset& dataset, const data::Split& split, const std::vector<size_t>& train,
               const std::vector<size_t>& val, int rank, int ranks) override {
    GRASP_CHECK(cfg_.semi.unlabelled_batch >= ranks, cfg_.source,
                ": key 'semi.unlabelled_batch': expected at least one unlabelled crop per data-parallel rank (", ranks,
                " ranks), got ", cfg_.semi.unlabelled_batch);
    rank_ = rank;
    ranks_ = ranks;
    dataset_ = &dataset;
    pool_.clear();
    for (size_t i : split.train)
      if (std::find(train.begin(), train.end(), i) == train.end() && std::find(val.begin(), val.end(), i) == val.end())
        pool_.push_back(i);
    GRASP_CHECK(!pool_.empty(), cfg_.source, ": key 'data.labels': '", cfg_.data.labels, "' labels every training image of split '",
                cfg_.data.split, "', so the mean teacher has no unlabelled image to learn from");
  }

  BatchLoss batch_loss(const data::Batch& batch, const std::vector<double>* global) override {
    BatchLoss out = supervised_->batch_loss(batch, global);
    const double w = consistency_ramp(cfg_.semi.consistency_weight, hook_->steps(), cfg_.semi.rampup_steps);
    if (w == 0) {  // nothing to learn from the teacher: exactly the supervised step
      out.terms.push_back(0.0);
      return out;
    }
    const nn::GraspLoss cons = consistency(hook_->steps());
    out.total = ag::add(out.total, ag::mul(cons.total, static_cast<float>(w)));
    out.terms[0] = out.total.item();
    out.terms.push_back(cons.total.item());
    return out;
  }

 private:
  // The consistency term of step `step`: its unlabelled crops (drawn from the pool by the step, so a
  // resume draws the same), the teacher's maps of each plain crop moved by the crop's transform T and
  // kept where the teacher is confident, against the student's maps of T(crop). Data-parallel, every
  // rank computes the teacher's maps of all u crops (no gradient, no collective: the global batch's
  // loss denominators without communication, and the teacher stays identical on every rank) and the
  // student's of its shard only, at the shard's place in the global batch (its dropout masks).
  nn::GraspLoss consistency(long step) {
    GRASP_CHECK(dataset_ != nullptr, "mean teacher: batch_loss before prepare");
    const SemiConfig& m = cfg_.semi;
    const data::SampleOptions options = supervised_->sample_options();
    const int u = m.unlabelled_batch;
    const int from = rank_ * u / ranks_, to = (rank_ + 1) * u / ranks_;  // this rank's crops
    std::vector<float> weak, strong;
    std::vector<StrongView> views;
    int channels = 0, size = 0;
    for (int k = 0; k < u; ++k) {
      const uint64_t seed = data::mix_seeds(cfg_.train.seed ^ 0x6d65616e74ull, static_cast<uint64_t>(step), static_cast<uint64_t>(k));
      data::Rng pick(seed);
      const size_t index = pool_[static_cast<size_t>(pick.uniform_int(0, static_cast<int64_t>(pool_.size()) - 1))];
      const data::Sample s = data::make_sample(*dataset_, index, {}, options);
      channels = s.channels;
      size = s.size;
      const StrongView v = draw_view(m, data::splitmix64(seed));
      std::vector<float> x = data::transform_planes(s.input, s.channels, s.size, v.plane);
      const size_t plane = static_cast<size_t>(s.size) * s.size;
      const size_t rgb_from = options.channels == data::InputChannels::kRgbd ? plane : 0;
      if (options.channels != data::InputChannels::kDepth)
        for (size_t i = rgb_from; i < x.size(); ++i) x[i] = static_cast<float>(x[i] * v.contrast + v.brightness);
      weak.insert(weak.end(), s.input.begin(), s.input.end());
      if (k >= from && k < to) strong.insert(strong.end(), x.begin(), x.end());
      views.push_back(v);
    }
    const int64_t n = u, c = channels, sz = size;
    const size_t plane = static_cast<size_t>(size) * size;
    std::vector<float> target;
    {
      ag::NoGradGuard no_grad;
      const bool was_training = teacher_->is_training();
      teacher_->eval();
      const nn::GraspOutput y = teacher_->forward(ag::Tensor::from_vector({n, c, sz, sz}, weak));  // [u, 1, S, S] each
      teacher_->train(was_training);
      for (int k = 0; k < u; ++k) {
        std::vector<float> maps(4 * plane);
        const float* planes[4] = {y.pos.data(), y.cos.data(), y.sin.data(), y.width.data()};
        for (int p = 0; p < 4; ++p) std::copy_n(planes[p] + k * plane, plane, maps.begin() + static_cast<long>(p * plane));
        std::vector<float> moved = data::transform_grasp_maps(maps, size, views[static_cast<size_t>(k)].plane);
        for (size_t i = 0; i < plane; ++i)
          if (!(moved[i] > m.confidence)) moved[i] = 0.0f;  // not confident: no grasp there
        target.insert(target.end(), moved.begin(), moved.end());
      }
    }
    if (ranks_ == 1) {
      const nn::GraspOutput pred = student_->forward(ag::Tensor::from_vector({n, c, sz, sz}, strong));
      return nn::grasp_loss(pred, ag::Tensor::from_vector({n, 4, sz, sz}, target), cfg_.loss);
    }
    const nn::GraspLossDenominators whole =
        nn::grasp_loss_denominators(ag::Tensor::from_vector({n, 4, sz, sz}, target), cfg_.loss);
    const std::vector<float> mine(target.begin() + static_cast<long>(4 * plane) * from,
                                  target.begin() + static_cast<long>(4 * plane) * to);
    ag::DataParallelContext shard = ag::data_parallel();
    shard.batch_offset = from;
    const ag::DataParallelScope at_shard(shard);
    const int64_t mine_n = to - from;
    const nn::GraspOutput pred = student_->forward(ag::Tensor::from_vector({mine_n, c, sz, sz}, strong));
    return nn::grasp_loss(pred, ag::Tensor::from_vector({mine_n, 4, sz, sz}, mine), cfg_.loss, &whole);
  }

  std::shared_ptr<nn::GraspModel> teacher_;
  std::shared_ptr<TeacherHook> hook_;
  const data::Dataset* dataset_ = nullptr;  // the run's, from prepare (it outlives the loop)
  std::vector<size_t> pool_;
  int rank_ = 0, ranks_ = 1;  // from prepare: this process's shard of the unlabelled crops
};

}  // namespace

std::unique_ptr<Objective> make_mean_teacher_objective(const TrainConfig& cfg) {
  return std::make_unique<MeanTeacherObjective>(cfg);
}

}  // namespace grasp::train
