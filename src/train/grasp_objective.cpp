// The grasp objective: smooth-L1 grasp maps on labelled images, validated by the rectangle metric.
#include "train/grasp_objective.h"

#include <algorithm>
#include <cmath>
#include <map>

#include "common/safetensors.h"
#include "data/open_dataset.h"
#include "data/split.h"
#include "eval/eval_run.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"
#include "nn/info.h"
#include "nn/loss.h"
#include "nn/serialize.h"
#include "nn/models/factory.h"
#include "nn/models/rginnet.h"

namespace grasp::train {

const MetricSchema& grasp_metric_schema() {
  static const MetricSchema schema{
      {{"loss", "total", 0, {40, 40, 40}},
       {"loss_pos", "pos", 0, {200, 80, 30}},
       {"loss_cos", "cos", 0, {40, 160, 40}},
       {"loss_sin", "sin", 0, {30, 30, 200}},
       {"loss_width", "width", 0, {160, 40, 160}}},
      {{"val_accuracy", "val acc", 1, {30, 120, 220}},
       {"val_loss", "val loss", 0, {150, 150, 0}},
       {"val_images", "", -1, {}}},
      {{"loss (log): training terms, validation total", true, NAN, NAN}, {"validation accuracy", false, 0.0, 1.0}},
      {}};  // loop: the training loop adds its own (nonfinite_skipped)
  return schema;
}

namespace {

std::string vqvae_mismatch(const nn::VQVAEConfig& want, const nn::VQVAEConfig& got) {
  std::string s;
  auto cmp = [&](const char* key, double a, double b) {
    if (a != b) s += str_cat(s.empty() ? "" : ", ", key, " ", b, " (config: ", a, ")");
  };
  cmp("in_channels", want.in_channels, got.in_channels);
  cmp("num_hiddens", want.num_hiddens, got.num_hiddens);
  cmp("num_residual_hiddens", want.num_residual_hiddens, got.num_residual_hiddens);
  cmp("num_residual_layers", want.num_residual_layers, got.num_residual_layers);
  cmp("embedding_dim (D)", want.embedding_dim, got.embedding_dim);
  cmp("num_embeddings (N)", want.num_embeddings, got.num_embeddings);
  return s;
}

}  // namespace

namespace {

// The model's named tensors (state dict) under one of `prefixes`; each prefix must name some.
std::vector<std::pair<std::string, ag::Tensor>> tensors_under(const nn::Module& model, const std::vector<std::string>& prefixes,
                                                              const TrainConfig& cfg, const char* key) {
  std::vector<std::pair<std::string, ag::Tensor>> out;
  const nn::NamedTensors all = model.state_dict();
  for (const auto& p : prefixes) {
    size_t found = 0;
    for (const auto& [name, t] : all)
      if (name == p || name.rfind(p + ".", 0) == 0) out.emplace_back(name, t), ++found;
    if (found) continue;
    std::string top;  // the first-level names, as a hint
    for (const auto& [name, t] : all) {
      const std::string first = name.substr(0, name.find('.'));
      if (top.find(" " + first + ",") == std::string::npos) top += " " + first + ",";
    }
    GRASP_FAIL(cfg.source, ": key 'model.", key, "': '", p, "' names no layer of this ", cfg.model.arch,
               " (its layers:", top.substr(0, top.size() - 1), ")");
  }
  return out;
}

// model.init_checkpoint: the checkpoint's weights, then init_reinit's layers put back to their fresh
// values and init_freeze's taken out of training.
void start_from_checkpoint(nn::GraspModel& model, const TrainConfig& cfg) {
  const std::string& path = cfg.init.checkpoint;
  GRASP_CHECK(std::filesystem::is_regular_file(path), cfg.source, ": key 'model.init_checkpoint': ", path, " does not exist");
  const auto meta = nn::read_checkpoint_meta(read_safetensors(path));
  GRASP_CHECK(meta.has_value(), cfg.source, ": key 'model.init_checkpoint': ", path,
              " is not a grasp checkpoint (no model metadata; import foreign weights with grasp import-torch)");
  GRASP_CHECK(meta->model.arch == cfg.model.arch && meta->model.input_channels == cfg.model.input_channels, cfg.source,
              ": key 'model.init_checkpoint': ", path, " holds a ", meta->model.arch, " of ", meta->model.input_channels,
              " input channels, but the config trains a ", cfg.model.arch, " of ", cfg.model.input_channels);
  std::vector<std::pair<std::string, ag::Tensor>> fresh;
  for (const auto& [name, t] : tensors_under(model, cfg.init.reinit, cfg, "init_reinit")) fresh.emplace_back(name, t.clone());
  nn::load_weights(model, path);
  std::map<std::string, ag::Tensor> by_name;
  for (const auto& [name, t] : model.state_dict()) by_name.emplace(name, t);
  for (const auto& [name, value] : fresh) by_name.at(name).copy_(value);
  for (auto& [name, t] : tensors_under(model, cfg.init.freeze, cfg, "init_freeze"))
    if (t.is_leaf() && t.requires_grad()) t.set_requires_grad(false);
}

}  // namespace

// An RGI-NNet's pretrained VQ-VAE (model.vqvae_checkpoint), checked against the config, frozen.
void load_frozen_vqvae(nn::GraspModel& model, const TrainConfig& cfg);

std::shared_ptr<nn::GraspModel> make_grasp_model(const TrainConfig& cfg) {
  auto model = nn::make_model(cfg.model);
  if (cfg.model.arch == "rginnet") load_frozen_vqvae(*model, cfg);
  // Last, so that an RGI-NNet checkpoint's decoder and GI-NNet replace the fresh ones.
  if (!cfg.init.checkpoint.empty()) start_from_checkpoint(*model, cfg);
  return model;
}

void load_frozen_vqvae(nn::GraspModel& model, const TrainConfig& cfg) {
  const std::string& path = cfg.model.vqvae_checkpoint;
  GRASP_CHECK(!path.empty(), cfg.source, ": key 'model.vqvae_checkpoint': expected the pretrained VQ-VAE of this rginnet");
  GRASP_CHECK(std::filesystem::is_regular_file(path), cfg.source, ": key 'model.vqvae_checkpoint': ", path,
              " does not exist");
  const SafeTensorsFile file = read_safetensors(path);
  const nn::VQVAEConfig found = nn::read_vqvae_config(file);
  const std::string mismatch = vqvae_mismatch(cfg.model.vqvae, found);
  GRASP_CHECK(mismatch.empty(), cfg.source, ": key 'model.vqvae_checkpoint': ", path,
              " holds a VQ-VAE that differs from the config's vqvae section: ", mismatch);
  static_cast<nn::RGINNet&>(model).load_pretrained_vqvae(path);
}

namespace {

class GraspObjective : public Objective {
 public:
  explicit GraspObjective(const TrainConfig& cfg) : Objective(cfg), model_(make_grasp_model(cfg)) {
    sample_.output_size = cfg.data.output_size;
    sample_.channels = eval::input_channels_for(cfg.model);
    sample_.target.quality =
        cfg.data.target_quality == "gaussian" ? data::TargetQuality::kGaussian : data::TargetQuality::kBox;
    sample_.target.width_scale = cfg.data.target_width_scale;
  }

  const MetricSchema& metrics() const override { return grasp_metric_schema(); }
  nn::Module& model() override { return *model_; }

  // An RGI-NNet whose VQ-VAE saw some of this run's test images (its config names the same data
  // root): they are not unseen, as the paper's protocol had it.
  std::vector<std::string> warnings(const data::Dataset& dataset, const data::Split& split) const override {
    if (cfg_.model.arch != "rginnet" || split.test.empty()) return {};
    const std::string& path = cfg_.model.vqvae_checkpoint;
    const auto meta = nn::read_checkpoint_meta(read_safetensors(path));
    if (!meta || meta->config_yaml.empty()) return {};
    const TrainConfig vq = parse_config(meta->config_yaml, path, {}, std::filesystem::path(path).parent_path());
    std::error_code ec;
    if (!std::filesystem::equivalent(vq.data.root, cfg_.data.root, ec)) return {};
    const auto ids = dataset.ids();
    const data::Split vq_split = data::make_split(ids, vq.data.split);
    std::vector<size_t> seen = vq.data.unlabelled.empty() ? vq_split.train : data::make_split(ids, vq.data.unlabelled).train;
    if (vq.data.unlabelled_include_test) seen.insert(seen.end(), vq_split.test.begin(), vq_split.test.end());
    size_t overlap = 0;
    for (size_t t : split.test) overlap += std::find(seen.begin(), seen.end(), t) != seen.end();
    if (overlap == 0) return {};
    return {str_cat("the VQ-VAE ", path, " was pretrained on ", overlap, " of this run's ", split.test.size(),
                    " test images (its data.split '", vq.data.split, "'", vq.data.unlabelled_include_test ? ", test images included" : "",
                    "): they are not unseen")};
  }
  const nn::ModelConfig& model_config() const override { return model_->config; }
  data::SampleOptions sample_options() const override { return sample_; }
  bool writes_labelled() const override { return cfg_.data.labels != "all"; }

  std::vector<size_t> training_images(const data::Dataset& dataset, const data::Split& split) const override {
    return data::select_labelled(dataset.ids(), split.train, cfg_.data.labels);
  }

  std::vector<double> loss_denominators(const data::Batch& batch) const override {
    const auto d = nn::grasp_loss_denominators(ag::Tensor::from_vector(batch.target_shape(), batch.target), cfg_.loss);
    return {d.quality, d.angle_width};
  }

  BatchLoss batch_loss(const data::Batch& batch, const std::vector<double>* global) override {
    ag::Tensor x = ag::Tensor::from_vector(batch.input_shape(), batch.input);   // [N, C, S, S]
    ag::Tensor t = ag::Tensor::from_vector(batch.target_shape(), batch.target);  // [N, 4, S, S]
    const nn::GraspLossDenominators whole = global ? nn::GraspLossDenominators{global->at(0), global->at(1)}
                                                   : nn::GraspLossDenominators{};
    nn::GraspLoss l = nn::grasp_loss(model_->forward(x), t, cfg_.loss, global ? &whole : nullptr);
    return {l.total, {l.total.item(), l.pos.item(), l.cos.item(), l.sin.item(), l.width.item()}};
  }

  // One forward per batch gives both the rectangle-metric accuracy and the grasp loss.
  Validation validate(const data::Dataset& dataset, const std::vector<size_t>& val) override {
    double loss_sum = 0;
    eval::EvalRunOptions o = eval_options("val", "val");
    o.on_batch = [&](const nn::GraspOutput& y, const std::vector<data::Sample>& samples) {
      const int64_t n = static_cast<int64_t>(samples.size()), s = samples.front().size;
      std::vector<float> ts;
      for (const auto& smp : samples) ts.insert(ts.end(), smp.target.begin(), smp.target.end());
      const ag::Tensor t = ag::Tensor::from_vector({n, 4, s, s}, std::move(ts));  // [n, 4, S, S]
      loss_sum += nn::grasp_loss(y, t, cfg_.loss).total.item() * static_cast<double>(n);
    };
    const eval::EvalResult r = eval::evaluate_model(*model_, dataset, val, o);
    Validation v;
    const double loss = loss_sum / static_cast<double>(std::max<size_t>(val.size(), 1));
    v.values = {{"val_accuracy", r.accuracy()}, {"val_loss", loss}, {"val_images", r.images()}};
    // Better accuracy, or the same accuracy at a lower loss (on a few images the accuracy moves in
    // large steps and ties are common); or the loss alone.
    v.score = cfg_.train.select_metric == "loss" ? std::pair{-loss, 0.0} : std::pair{r.accuracy(), -loss};
    return v;
  }

  TestReport test(const std::filesystem::path& best, const data::Dataset& dataset, const std::vector<size_t>& test,
                  const std::string& label, const RunFiles& files) override {
    auto model = nn::load_model(best);
    eval::ContactSheet sheet;
    auto r = eval::evaluate_model(*model, dataset, test, eval_options(label, cfg_.data.split),
                                        [&](const eval::EvalImageEvent& e) {
                                          sheet.add(e.sample.rgb, e.sample.gt, e.result.grasps, e.result.success,
                                                    e.sample.id, e.result.max_iou);
                                        });
    const auto meta = nn::read_checkpoint_meta(read_safetensors(best));
    if (meta) r.epoch = static_cast<int>(meta->epoch);  // the epoch the loop selected (1-based)
    TestReport rep;
    rep.images = r.images();
    rep.correct = r.correct();
    rep.table = eval::markdown_table({r});
    files.write_text("test_eval.md", "# Test accuracy of " + best.string() + "\n\n" + rep.table);
    eval::write_json(files.dir() / "test_eval.json", {r});
    files.write_image("test_sheet.jpg", sheet.render(label + " on " + cfg_.data.split));
    rep.summary = str_cat(r.correct(), "/", r.images(), " (", label, ")");
    return rep;
  }

 private:
  eval::EvalRunOptions eval_options(const std::string& label, const std::string& split) const {
    eval::EvalRunOptions o;
    o.eval.detect.peaks.num_peaks = cfg_.eval.top_k;
    o.eval.metric.iou_threshold = cfg_.eval.iou_threshold;
    o.output_size = sample_.output_size;
    o.batch_size = 8;
    o.channels = sample_.channels;
    o.target = sample_.target;
    o.label = label;
    o.split = split;
    return o;
  }

  std::shared_ptr<nn::GraspModel> model_;
  data::SampleOptions sample_;
};

}  // namespace

std::unique_ptr<Objective> make_grasp_objective(const TrainConfig& cfg) { return std::make_unique<GraspObjective>(cfg); }

}  // namespace grasp::train
