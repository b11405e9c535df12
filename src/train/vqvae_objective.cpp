// The VQ-VAE objective: which images it sees without labels, its loss, validation and test reports.
#include "train/vqvae_objective.h"

#include <algorithm>
#include <cmath>

#include "data/open_dataset.h"
#include "eval/reconstruct.h"
#include "nn/checkpoint.h"
#include "nn/info.h"
#include "nn/models/vqvae.h"

namespace grasp::train {

const MetricSchema& vqvae_metric_schema() {
  static const MetricSchema schema{
      {{"loss", "total", 0, {40, 40, 40}},
       {"recon_mse", "recon mse", 0, {200, 80, 30}},
       {"commitment", "commit", 0, {40, 160, 40}},
       {"perplexity", "perplexity", 2, {30, 30, 200}},
       {"restarted_codes", "", -1, {}}},
      {{"val_mse", "val mse", 0, {150, 150, 0}},
       {"val_psnr", "val PSNR", 1, {30, 120, 220}},
       {"val_perplexity", "val perpl.", 2, {160, 40, 160}},
       {"codes_in_use", "val codes", 2, {40, 160, 40}},
       {"dead_codes", "dead codes", 2, {60, 60, 60}}},
      {{"loss (log): training terms, validation MSE", true, NAN, NAN},
       {"validation PSNR (dB)", false, NAN, NAN},
       {"codebook: perplexity, codes in use, dead", false, NAN, NAN}},
      {}};  // loop: the training loop adds its own (nonfinite_skipped)
  return schema;
}

namespace {

class VQVAEObjective : public Objective {
 public:
  explicit VQVAEObjective(const TrainConfig& cfg) : Objective(cfg), model_(std::make_shared<nn::VQVAE>(cfg.model.vqvae)) {
    sample_.output_size = cfg.data.output_size;
    sample_.channels = data::InputChannels::kRgb;
    GRASP_CHECK(cfg.data.output_size % 4 == 0, cfg.source, ": key 'data.output_size': expected a multiple of 4 for a ",
                "VQ-VAE (two stride-2 stages), got ", cfg.data.output_size);
  }

  const MetricSchema& metrics() const override { return vqvae_metric_schema(); }
  nn::Module& model() override { return *model_; }
  const nn::ModelConfig& model_config() const override { return cfg_.model; }
  data::SampleOptions sample_options() const override { return sample_; }
  std::string describe() override {
    return str_cat("vqvae (K=", model_->config.num_embeddings, ", D=", model_->config.embedding_dim, ", ",
                   nn::num_trainable_parameters(*model_), " trainable parameters)");
  }

  std::unique_ptr<data::Dataset> open_data() const override {
    if (cfg_.data.unlabelled_roots.empty()) return data::open_dataset(dataset_spec(cfg_.data.root));
    std::vector<std::unique_ptr<data::Dataset>> parts;
    parts.push_back(data::open_dataset(dataset_spec(cfg_.data.root)));
    for (const auto& r : cfg_.data.unlabelled_roots) parts.push_back(data::open_dataset(dataset_spec(r)));
    return std::make_unique<data::CombinedDataset>(std::move(parts));
  }

  data::Split split(const data::Dataset& dataset) const override {
    const auto* combined = dynamic_cast<const data::CombinedDataset*>(&dataset);
    std::vector<std::string> ids = dataset.ids();
    if (combined) ids.resize(combined->first_part_size());  // the split is of data.root alone
    return data::make_split(ids, cfg_.data.split);
  }

  // data.unlabelled (default: every data.root image but the test split), the test images too with
  // unlabelled_include_test, then every image of the extra roots.
  std::vector<size_t> training_images(const data::Dataset& dataset, const data::Split& split) const override {
    const auto* combined = dynamic_cast<const data::CombinedDataset*>(&dataset);
    const size_t primary = combined ? combined->first_part_size() : dataset.size();
    std::vector<std::string> ids = dataset.ids();
    ids.resize(primary);
    std::vector<size_t> pool = cfg_.data.unlabelled.empty() ? split.train : data::make_split(ids, cfg_.data.unlabelled).train;
    if (cfg_.data.unlabelled_include_test) pool.insert(pool.end(), split.test.begin(), split.test.end());
    std::sort(pool.begin(), pool.end());
    pool.erase(std::unique(pool.begin(), pool.end()), pool.end());
    sees_test_ = std::any_of(pool.begin(), pool.end(),
                             [&](size_t i) { return std::binary_search(split.test.begin(), split.test.end(), i); });
    for (size_t i = primary; i < dataset.size(); ++i) pool.push_back(i);
    GRASP_CHECK(!pool.empty(), cfg_.source, ": key 'data.unlabelled': '", cfg_.data.unlabelled, "' leaves no image");
    return pool;
  }

  std::string reference_protocol() const override {
    const std::string base = Objective::reference_protocol();
    if (!sees_test_) return base;
    return base.empty() ? "the VQ-VAE trains on the TEST images too" : base + "; the VQ-VAE trains on the TEST images too";
  }

  BatchLoss batch_loss(const data::Batch& batch, const std::vector<double>* global) override {
    const ag::Tensor x = ag::Tensor::from_vector(batch.input_shape(), batch.input);  // [N, 3, S, S]
    nn::VQVAEOutput out = model_->forward(x);
    const ag::Tensor recon = ag::mse_loss(out.reconstruction, x);
    ag::Tensor total = model_->loss(out, x);
    // Means over the images (and their pixels): a shard's share of the global batch's is n / N.
    const double share = global ? static_cast<double>(batch.n) / global->at(0) : 1.0;
    // Buffers only (the quantised values of this batch are already taken): safe before backward.
    int restarted = 0;
    if (cfg_.vqvae.restart_dead_codes)
      restarted = model_->vq->restart_dead_codes(out.z, cfg_.vqvae.dead_code_threshold, nn::generator());
    if (global) total = ag::mul(total, static_cast<float>(share));
    return {total, {total.item(), recon.item() * share, out.vq_loss.item() * share, out.perplexity.item() * share,
                    restarted * share}};
  }

  Validation validate(const data::Dataset& dataset, const std::vector<size_t>& val) override {
    const auto r = eval::evaluate_reconstruction(*model_, dataset, val, sample_.output_size, 8);
    Validation v;
    v.values = {{"val_mse", r.mean_mse},
                {"val_psnr", r.mean_psnr},
                {"val_perplexity", r.perplexity},
                {"codes_in_use", r.codes_in_use},
                {"dead_codes", model_->vq->count_dead_codes(cfg_.vqvae.dead_code_threshold)}};
    v.score = {-r.mean_mse, 0.0};
    return v;
  }

  TestReport test(const std::filesystem::path& best, const data::Dataset& dataset, const std::vector<size_t>& test,
                  const std::string& label, const RunFiles& files) override {
    auto vqvae = nn::load_vqvae(best);
    eval::ReconstructionSheet sheet;
    const auto r = eval::evaluate_reconstruction(
        *vqvae, dataset, test, sample_.output_size, 8,
        [&](const eval::ReconstructedImage& im, const cv::Mat& in, const cv::Mat& out) { sheet.add(in, out, im); });
    TestReport rep;
    rep.images = static_cast<int>(r.images.size());
    rep.table = eval::reconstruction_table(r, label, cfg_.data.split);
    files.write_text("test_eval.md", "# Test reconstruction of " + best.string() + "\n\n" + rep.table);
    files.write_text("test_eval.json", eval::reconstruction_json(r, label, cfg_.data.split));
    files.write_image("test_sheet.jpg", sheet.render(label + " on " + cfg_.data.split));
    char line[128];
    std::snprintf(line, sizeof line, "mean PSNR %.2f dB, MSE %.5f over %d images (", r.mean_psnr, r.mean_mse, rep.images);
    rep.summary = line + label + ")";
    return rep;
  }

 private:
  std::shared_ptr<nn::VQVAE> model_;
  data::SampleOptions sample_;
  mutable bool sees_test_ = false;
};

}  // namespace

std::unique_ptr<Objective> make_vqvae_objective(const TrainConfig& cfg) { return std::make_unique<VQVAEObjective>(cfg); }

}  // namespace grasp::train
