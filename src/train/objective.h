// What one kind of training adds to the shared loop: its model and images, the loss of a batch,
// validation, and the final test (PyTorch Lightning's training_step / validation_step split).
#pragma once
#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "autograd/tensor.h"
#include "data/dataset.h"
#include "data/loader.h"
#include "data/open_dataset.h"
#include "data/split.h"
#include "nn/module.h"
#include "train/config.h"
#include "train/hooks.h"
#include "train/metrics.h"
#include "train/run_files.h"

namespace grasp::train {

// The loss of one training batch: `total` is optimised; terms[i] is the batch mean of
// metrics().train[i] (terms[0] = total), averaged over the epoch's images by the loop.
struct BatchLoss {
  ag::Tensor total;
  std::vector<double> terms;
};

struct Validation {
  std::map<std::string, double> values;  // by metrics().val names
  std::pair<double, double> score;       // higher is better, compared in order (e.g. accuracy, then -loss)
};

struct TestReport {
  int images = 0;
  int correct = -1;      // grasp objectives: images whose grasp was right; -1 where it does not apply
  std::string table;     // Markdown table (also in test_eval.md)
  std::string summary;   // one line for train.log
};

class Objective {
 public:
  virtual ~Objective() = default;
  virtual const MetricSchema& metrics() const = 0;
  virtual nn::Module& model() = 0;
  virtual const nn::ModelConfig& model_config() const = 0;  // checkpoint metadata
  virtual data::SampleOptions sample_options() const = 0;
  // The images the run reads (default: data.root as data.dataset).
  virtual std::unique_ptr<data::Dataset> open_data() const;
  // The train/test split of the dataset (default: data.split over every image).
  virtual data::Split split(const data::Dataset& dataset) const;
  // Which images it trains on (validation is carved from them), given data.split over the dataset.
  virtual std::vector<size_t> training_images(const data::Dataset& dataset, const data::Split& split) const = 0;
  // Images it also trains on besides training_images() (self-training's pseudo-labelled ones), added
  // after validation is carved out: never validated on. Default: none.
  virtual std::vector<size_t> more_training_images(const data::Dataset& /*dataset*/, const data::Split& /*split*/) const {
    return {};
  }
  // Non-empty when the run reproduces the original's leak ("the TEST split is validation", ...).
  virtual std::string reference_protocol() const;
  // split.txt's "labelled" lines (grasp objectives with a label fraction); empty: none written.
  virtual bool writes_labelled() const { return false; }
  virtual std::string describe();  // for train.log, e.g. "ginnet (592300 trainable parameters)"

  // Once before training, with the run's images: `train` (labelled, validation carved out), `val`,
  // and this process's place among the data-parallel ranks (rank 0 of 1 alone). An objective that
  // also reads the split's other images (the unlabelled ones) keeps what it needs here. Default: nothing.
  virtual void prepare(const data::Dataset& /*dataset*/, const data::Split& /*split*/,
                       const std::vector<size_t>& /*train*/, const std::vector<size_t>& /*val*/, int /*rank*/,
                       int /*ranks*/) {}

  // What the batch's loss terms are means over (default: {images}; the grasp loss: its pixel
  // weights' sums). A data-parallel loop sums them over the ranks into the global batch's.
  virtual std::vector<double> loss_denominators(const data::Batch& batch) const;
  // Model in training mode, gradients on. `global`: null alone; in a data-parallel run the global
  // batch's loss_denominators, and the loss and terms returned are this shard's share of the global
  // batch's (their sums over the ranks are the global batch's loss and terms).
  virtual BatchLoss batch_loss(const data::Batch& batch, const std::vector<double>* global) = 0;
  virtual Validation validate(const data::Dataset& dataset, const std::vector<size_t>& val) = 0;
  // The checkpoint at `best` on the test images, once at the end; writes test_eval.* and test_sheet.jpg.
  virtual TestReport test(const std::filesystem::path& best, const data::Dataset& dataset,
                          const std::vector<size_t>& test, const std::string& label, const RunFiles& files) = 0;
  // What makes this run's test score mean less than it seems, given its split (one line each; the
  // loop adds "warning: " and says each once, at a fresh run's start). Default: none.
  virtual std::vector<std::string> warnings(const data::Dataset& /*dataset*/, const data::Split& /*split*/) const {
    return {};
  }
  // What the objective does around the loop's steps and epochs (e.g. a teacher's EMA after each
  // step), with state that resumes exactly; called before the caller's hooks. Default: none.
  virtual std::vector<std::shared_ptr<TrainHook>> hooks() { return {}; }

 protected:
  explicit Objective(const TrainConfig& cfg) : cfg_(cfg) {}
  data::DatasetSpec dataset_spec(const std::string& root) const;  // root as data.dataset / jacquard_depth
  const TrainConfig& cfg_;
};

// The objective cfg.train.objective names (grasp: ginnet, grconvnet, ggcnn, rginnet; vqvae: the VQ-VAE).
// Builds the model (seeded before by the loop); an rginnet loads and freezes its VQ-VAE here.
std::unique_ptr<Objective> make_objective(const TrainConfig& cfg);

}  // namespace grasp::train
