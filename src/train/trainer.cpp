// The one training loop (epochs, batches, optimizer, schedule, progress, signals, atomic
// checkpoints, exact resume, early stopping, metrics) shared by every objective.
#include "train/trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>

#include "autograd/kernels/conv.h"
#include "common/check.h"
#include "common/fault.h"
#include "common/scoped_threads.h"
#include "common/safetensors.h"
#include "data/loader.h"
#include "data/split.h"
#include "nn/checkpoint.h"
#include "nn/info.h"
#include "nn/serialize.h"
#include "train/data_parallel.h"
#include "train/hooks.h"
#include "train/objective.h"
#include "train/process_group.h"
#include "train/run_files.h"

namespace grasp::train {

namespace {

using Clock = std::chrono::steady_clock;

// Validation images drawn from the training ids (seeded), never from the test ids.
void carve_validation(std::vector<size_t>& train, std::vector<size_t>& val, double fraction, uint64_t seed) {
  if (fraction <= 0 || train.size() < 2) return;
  std::vector<size_t> order = train;
  std::mt19937_64 gen(seed);
  std::shuffle(order.begin(), order.end(), gen);
  const size_t n_val = std::clamp<size_t>(static_cast<size_t>(std::ceil(fraction * train.size())), 1, train.size() - 1);
  val.assign(order.begin(), order.begin() + static_cast<long>(n_val));
  std::sort(val.begin(), val.end());
  std::vector<size_t> rest;
  std::set_difference(train.begin(), train.end(), val.begin(), val.end(), std::back_inserter(rest));
  train = rest;
}

// Everything besides tensors that an exact resume needs.
struct LoopState {
  int epoch = 0;             // current (0-based) epoch
  int batch = 0;             // batches already done in it
  std::vector<double> sums;  // image-weighted sums of the objective's training terms in this epoch
  long images = 0;
  double seconds = 0;
  int best_epoch = -1;
  std::pair<double, double> best_score{-1e300, -1e300};
  bool has_best = false;
  int stale_epochs = 0;
  int nonfinite_skipped = 0;   // steps skipped for a non-finite loss or gradient in this epoch
  int nonfinite_in_a_row = 0;  // the latest steps, all skipped
  std::vector<EpochMetrics> history;
  nlohmann::json hooks = nlohmann::json::object();  // the hooks' states (HookList::state)

  std::string to_json_text() const {
    nlohmann::json j = {{"epoch", epoch},
                        {"batch", batch},
                        {"sums", sums},
                        {"images", images},
                        {"seconds", seconds},
                        {"best_epoch", best_epoch},
                        {"best_score", {best_score.first, best_score.second}},
                        {"has_best", has_best},
                        {"stale_epochs", stale_epochs},
                        {"nonfinite_skipped", nonfinite_skipped},
                        {"nonfinite_in_a_row", nonfinite_in_a_row},
                        {"hooks", hooks}};
    j["history"] = nlohmann::json::array();
    for (const auto& m : history) j["history"].push_back(to_json(m));
    return j.dump();
  }
  static LoopState from_json_text(const std::string& text, size_t terms, const std::string& source) {
    try {
      const auto j = nlohmann::json::parse(text);
      LoopState s;
      s.epoch = j.at("epoch");
      s.batch = j.at("batch");
      s.sums = j.at("sums").get<std::vector<double>>();
      GRASP_CHECK(s.sums.size() == terms, "expected ", terms, " loss sums, got ", s.sums.size());
      s.images = j.at("images");
      s.seconds = j.at("seconds");
      s.best_epoch = j.at("best_epoch");
      s.best_score = {j.at("best_score").at(0), j.at("best_score").at(1)};
      s.has_best = j.at("has_best");
      s.stale_epochs = j.at("stale_epochs");
      s.nonfinite_skipped = j.value("nonfinite_skipped", 0);  // absent in checkpoints of older versions
      s.nonfinite_in_a_row = j.value("nonfinite_in_a_row", 0);
      s.hooks = j.value("hooks", nlohmann::json::object());
      for (const auto& m : j.at("history")) s.history.push_back(epoch_metrics_from_json(m));
      return s;
    } catch (const std::exception& e) {
      GRASP_FAIL(source, ": cannot resume: corrupt training state in the checkpoint metadata (", e.what(), ")");
    }
  }
};

std::string val_ids_text(const std::vector<std::string>& ids, const std::vector<size_t>& val, bool on_test) {
  std::ostringstream v;
  v << "# validation images (" << (on_test ? "the TEST split: reference protocol" : "drawn from the training ids")
    << ")\n";
  for (size_t i : val) v << ids[i] << "\n";
  return v.str();
}

// "loss 0.1234 (pos 0.1 cos ...)" of an epoch, and its validation values.
std::string epoch_text(const MetricSchema& schema, const EpochMetrics& m) {
  std::string s = str_cat("loss ", m.get(schema.train[0].name));
  std::string terms;
  for (size_t i = 1; i < schema.train.size(); ++i)
    if (!schema.train[i].legend.empty()) terms += str_cat(terms.empty() ? "" : " ", schema.train[i].legend, " ", m.get(schema.train[i].name));
  if (!terms.empty()) s += " (" + terms + ")";
  s += str_cat(" lr ", m.lr);
  for (const auto& spec : schema.val)
    if (m.has(spec.name)) s += str_cat(" ", spec.name, " ", m.get(spec.name));
  for (const auto& spec : schema.loop)
    if (m.get(spec.name, 0) > 0) s += str_cat(" ", spec.name, " ", m.get(spec.name));
  return s;
}

// metrics.csv's count of the steps train.on_nonfinite: skip left out (a column of skipping runs only).
const MetricSpec kNonfiniteSkipped{"nonfinite_skipped", "", -1, {}};

// metrics.csv's seconds a data-parallel epoch spent in collectives (mostly the gradient allreduce).
const MetricSpec kCollectiveSeconds{"allreduce_s", "", -1, {}};

// What is not finite in a step: "" (all finite), "loss (nan)" or "gradient of conv1.weight (inf)".
std::string nonfinite_in(double total, const std::vector<double>& terms) {
  if (!std::isfinite(total)) return str_cat("loss (", total, ")");
  for (double t : terms)
    if (!std::isfinite(t)) return str_cat("loss term (", t, ")");
  return "";
}
std::string nonfinite_in(const nn::NamedTensors& params) {
  for (const auto& [name, p] : params) {
    const ag::Tensor g = p.grad();
    if (!g.defined()) continue;
    const float* d = g.data();
    for (int64_t i = 0, n = g.numel(); i < n; ++i)
      if (!std::isfinite(d[i])) return str_cat("gradient of ", name, " (", d[i], ")");
  }
  return "";
}

// GRASP_FAULT_STEP=N:nan_grad: a NaN in the first gradient of step N (its loss stays finite).
void poison_first_gradient(const nn::NamedTensors& params) {
  for (const auto& [name, p] : params)
    if (p.grad().defined()) {
      p.grad().data()[0] = std::numeric_limits<float>::quiet_NaN();
      return;
    }
}

// The model's state besides its trainable parameters (batch-norm statistics, a VQ-VAE's EMA
// codebook), which a forward pass may change: kept before a step, put back when it is skipped.
// Removes a run folder that this run created if the run fails before its first step (a missing
// dataset file, a bad label spec...): a failed start leaves nothing behind. A folder that existed
// (a resume, or one the user made) is never removed.
class FreshRunGuard {
 public:
  FreshRunGuard(std::filesystem::path dir, bool active) : dir_(std::move(dir)) {
    std::error_code ec;
    armed_ = active && !std::filesystem::exists(dir_, ec);
  }
  ~FreshRunGuard() {
    if (!armed_ || std::uncaught_exceptions() == 0) return;
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  void started() { armed_ = false; }
  FreshRunGuard(const FreshRunGuard&) = delete;
  FreshRunGuard& operator=(const FreshRunGuard&) = delete;

 private:
  std::filesystem::path dir_;
  bool armed_ = false;
};

struct ModelStateCopy {
  std::vector<std::pair<ag::Tensor, ag::Tensor>> kept;  // (live tensor, copy)
  void take(const nn::Module& model, const nn::NamedTensors& trainable) {
    kept.clear();
    for (const auto& entry : model.state_dict()) {
      const ag::Tensor& t = entry.second;  // a named reference: clang 14 cannot capture a structured binding
      const bool is_trainable =
          std::any_of(trainable.begin(), trainable.end(), [&](const auto& p) { return p.second.impl() == t.impl(); });
      if (!is_trainable) kept.emplace_back(t, t.clone());
    }
  }
  void restore() {
    for (auto& [live, copy] : kept) live.copy_(copy);
  }
};

}  // namespace

RunSummary run_training(const TrainConfig& cfg, const RunOptions& opt) {
  namespace fs = std::filesystem;
  GRASP_CHECK(!opt.run_dir.empty(), "train: no run directory given");
  const fs::path last_ckpt = opt.run_dir / "checkpoints" / "last.safetensors";
  if (opt.resume) GRASP_CHECK(fs::exists(last_ckpt), "train --resume: ", last_ckpt.string(), " does not exist");
  // train.precision for the whole run (training steps, validation, the test evaluation): the conv
  // GEMMs only; weights, batch-norm statistics, the loss and the optimizer state stay float32. Set
  // before the run directory is touched, so a CPU without bf16 fails with nothing written.
  const kernels::ThreadConvPrecision precision(kernels::conv_precision_from_name(cfg.train.precision, "train.precision"));
  // Every path the run reads, checked before its folder exists; a fresh run that fails before its
  // first step leaves no folder behind (FreshRunGuard).
  check_paths(cfg);
  // Data-parallel (mpirun -np P): every rank trains, rank 0 alone writes the run directory.
  ProcessGroup& group = opt.group ? *opt.group : ProcessGroup::world();
  FreshRunGuard fresh(opt.run_dir, !opt.resume && group.rank() == 0);
  RunFiles files(opt.run_dir, group.rank() == 0);
  const ScopedThreads threads(cfg.train.threads);
  RunObserver* const observer = group.rank() == 0 ? opt.observer : nullptr;  // rank 0 speaks for the run
  auto tell = [&](const auto&... args) {
    if (observer) observer->message(str_cat(args...));
  };

  // Model first (seeded), so that a run's initial weights do not depend on its data.
  nn::manual_seed(cfg.train.seed);
  std::unique_ptr<Objective> objective = make_objective(cfg);
  MetricSchema schema = objective->metrics();
  const bool skip_nonfinite = cfg.train.on_nonfinite == "skip";
  if (skip_nonfinite) schema.loop.push_back(kNonfiniteSkipped);
  if (group.distributed()) schema.loop.push_back(kCollectiveSeconds);
  nn::Module& model = objective->model();

  // Data and splits.
  auto dataset = objective->open_data();
  const auto ids = dataset->ids();
  const data::Split split = objective->split(*dataset);
  std::vector<size_t> train_idx = objective->training_images(*dataset, split);
  const std::vector<size_t> labelled = train_idx;
  std::vector<size_t> val_idx;
  const bool select_on_test = cfg.train.select_on == "test";
  if (select_on_test) val_idx = split.test;
  else carve_validation(train_idx, val_idx, cfg.data.val_fraction, cfg.data.val_seed);
  if (cfg.train.max_val_images > 0 && static_cast<int>(val_idx.size()) > cfg.train.max_val_images)
    val_idx.resize(static_cast<size_t>(cfg.train.max_val_images));
  for (size_t i : objective->more_training_images(*dataset, split)) train_idx.push_back(i);
  std::sort(train_idx.begin(), train_idx.end());
  train_idx.erase(std::unique(train_idx.begin(), train_idx.end()), train_idx.end());
  GRASP_CHECK(!train_idx.empty(), "train: split '", cfg.data.split, "' with labels '", cfg.data.labels,
              "' leaves no training image");
  objective->prepare(*dataset, split, train_idx, val_idx, group.rank(), group.size());
  const std::string protocol = objective->reference_protocol();
  {
    data::Split fit = split;
    fit.train = train_idx;
    if (group.rank() == 0)
      data::write_split_file(opt.run_dir / "split.txt", ids, fit, objective->writes_labelled() ? &labelled : nullptr);
    files.write_text("val_ids.txt", val_ids_text(ids, val_idx, select_on_test));
  }
  // Written as files in their folders say paths (relative to the folder, ${GRASP_SHARED_DIR}/...).
  files.write_text("config.yaml", to_yaml(cfg, opt.run_dir));
  const std::string resolved = to_yaml(cfg, opt.run_dir / "checkpoints");

  const nn::NamedTensors params = nn::trainable_parameters(model);
  std::unique_ptr<nn::Optimizer> optimizer;
  if (cfg.optim.name == "sgd")
    optimizer = std::make_unique<nn::Sgd>(params, nn::SgdOptions{cfg.optim.lr, cfg.optim.momentum, cfg.optim.weight_decay});
  else
    optimizer = std::make_unique<nn::Adam>(
        params, nn::AdamOptions{cfg.optim.lr, cfg.optim.beta1, cfg.optim.beta2, cfg.optim.eps, cfg.optim.weight_decay});

  data::LoaderOptions lo;
  lo.batch_size = static_cast<size_t>(cfg.train.batch_size);
  lo.shuffle = true;
  lo.seed = cfg.train.seed;
  lo.augment = cfg.augment;
  lo.sample = objective->sample_options();
  lo.shard = static_cast<size_t>(group.rank());
  lo.shards = static_cast<size_t>(group.size());
  if (group.distributed()) {
    const size_t b = lo.batch_size, rest = train_idx.size() % b, p = lo.shards;
    GRASP_CHECK(std::min(b, train_idx.size()) >= p && (rest == 0 || rest >= p), "train: ", p,
                " ranks need at least ", p, " images in every batch, but ", train_idx.size(), " training images in batches of ",
                b, " leave ", rest == 0 ? std::min(b, train_idx.size()) : rest, " in the last one (change train.batch_size or the ranks)");
  }
  data::Loader loader(*dataset, train_idx, lo);
  const int batches_per_epoch =
      cfg.train.steps_per_epoch > 0 ? cfg.train.steps_per_epoch : static_cast<int>(loader.batches_per_epoch());

  LoopState st;
  st.sums.assign(schema.train.size(), 0.0);
  if (opt.resume) {
    const auto meta = nn::read_checkpoint_meta(read_safetensors(last_ckpt));
    GRASP_CHECK(meta.has_value(), last_ckpt.string(), ": not a checkpoint written by grasp train");
    GRASP_CHECK(meta->model.arch == cfg.model.arch, last_ckpt.string(), ": holds a '", meta->model.arch,
                "' model but the configuration asks for '", cfg.model.arch, "'");
    nn::load_weights(model, last_ckpt);
    nn::load_optimizer_state(last_ckpt, *optimizer);
    st = LoopState::from_json_text(meta->extra_json, schema.train.size(), last_ckpt.string());
    const int stale = files.stale_temporaries();
    // Trained to the end (the epochs asked now, or stopped early) and tested, the last thing a run does.
    const bool stopped_early =
        cfg.train.early_stopping_patience > 0 && st.stale_epochs >= cfg.train.early_stopping_patience;
    if ((st.epoch >= cfg.train.epochs || stopped_early) && fs::exists(opt.run_dir / "test_eval.json")) {
      tell("train: ", opt.run_dir.string(), " already finished (", st.epoch, " epochs, tested: test_eval.json); ",
           "nothing to do");
      RunSummary done;
      done.epochs_done = st.epoch;
      done.best_epoch = st.best_epoch;
      done.already_finished = true;
      return done;
    }
    files.log("resumed from ", last_ckpt.string(), " at epoch ", st.epoch + 1, ", batch ", st.batch, ", step ",
              optimizer->steps(), stale > 0 ? str_cat("; removed ", stale, " half-written temporary file(s)") : "");
    tell("train: resumed at epoch ", st.epoch + 1, ", batch ", st.batch, " (step ", optimizer->steps(), ") from ",
         last_ckpt.string());
  } else {
    files.log("run ", opt.run_dir.string(), ": ", objective->describe(), " on ", dataset->name(), " ", cfg.data.root,
              ": ", train_idx.size(), " train, ", val_idx.size(),
              select_on_test ? " validation = TEST split (reference protocol)" : " validation", ", ", split.test.size(),
              " test images", protocol.empty() ? "" : " [reference protocol: " + protocol + "]");
  }
  // What makes a run's numbers mean less than they seem, said once (train.log and stderr), at its start.
  auto warn = [&](const std::string& what) {
    files.log("warning: ", what);
    tell("train: warning: ", what);
  };
  if (!opt.resume && !split.test.empty() && split.test == split.train)
    warn(str_cat("data.split '", cfg.data.split, "' tests on the training images: the test score is not held out"));
  if (!opt.resume && !select_on_test && !val_idx.empty() && val_idx.size() < 5)
    warn(str_cat(val_idx.size(), " validation image(s) choose the best epoch: its accuracy moves in steps of ",
                 100 / static_cast<int>(val_idx.size()), " %, so the choice is mostly chance (more images: ",
                 "data.val_fraction; none, keeping the last epoch: data.val_fraction 0)"));
  if (!opt.resume)
    for (const auto& w : objective->warnings(*dataset, split)) warn(w);
  if (!dataset->dropped_rects().empty())
    files.log("warning: ", dataset->dropped_rects().size(), " ground-truth rectangles cannot be a grasp and were dropped (first: ",
              dataset->dropped_rects().front(), ")");
  tell("train: ", cfg.model.arch, ", ", train_idx.size(), " train / ", val_idx.size(), " val / ", split.test.size(),
       " test images, ", batches_per_epoch, " batches of ", cfg.train.batch_size, " per epoch, ", cfg.train.epochs,
       " epochs", protocol.empty() ? "" : " (reference protocol: " + protocol + ")");
  DataParallel dp(group, model, params, cfg.train.sync_batchnorm);
  if (dp.active()) {
    dp.broadcast_state();  // the same start on every rank (they are seeded alike; this makes sure)
    files.log("data-parallel: ", dp.ranks(), " ranks, each a shard of every batch of ", cfg.train.batch_size,
              cfg.train.sync_batchnorm ? ", synchronised batch norm" : ", per-rank batch norm");
    tell("train: ", dp.ranks(), " ranks (", cfg.train.sync_batchnorm ? "synchronised" : "per-rank",
         " batch norm), rank 0 writes ", opt.run_dir.string());
  }

  // After every step: the objective's hooks (e.g. a teacher's EMA), the caller's, then the crash
  // tests' fault point (common/fault.h: a SIGKILL at GRASP_FAULT_STEP=N:kill).
  HookList hooks;
  for (auto& h : objective->hooks()) hooks.add(h);
  for (auto& h : opt.hooks) hooks.add(h);
  if (opt.after_step)
    hooks.add(after_step_hook("run_options.after_step", [&](const StepInfo& i) { opt.after_step(i.epoch, i.batches_done); }));
  hooks.add(after_step_hook("fault_point", [](const StepInfo& i) { fault_point_after_step(i.step); }));
  if (opt.resume) {
    hooks.load_state(st.hooks);
    hooks.load_tensors(read_safetensors(last_ckpt));
  }

  bool have_last = opt.resume;  // last.safetensors holds this run's state
  auto save = [&](const std::string& name) {
    nn::CheckpointMeta meta;
    meta.model = objective->model_config();
    meta.step = optimizer->steps();
    meta.epoch = st.epoch;
    meta.config_yaml = resolved;
    st.hooks = hooks.state();
    meta.extra_json = st.to_json_text();
    const auto hook_tensors = hooks.stored_tensors();
    files.save_checkpoint(name, model, optimizer.get(), meta, &hook_tensors);
    if (name == "last") have_last = true;
  };
  // A non-finite step that ends the run: one line (train.log and the error), the last checkpoint untouched.
  auto stop_nonfinite = [&](const std::string& what, long step, const data::Batch& batch) {
    const std::string streak =
        skip_nonfinite ? str_cat(st.nonfinite_in_a_row, " non-finite steps in a row (train.max_nonfinite_in_a_row ",
                                 cfg.train.max_nonfinite_in_a_row, "), the last: ")
                       : "";
    const std::string msg = str_cat(
        "train: stopped: ", streak, "non-finite ", what, " at epoch ", st.epoch + 1, ", batch ", st.batch + 1,
        " (global step ", step, "), images ", batch.ids, "; the last good checkpoint is ",
        have_last ? last_ckpt.string() + " (continue with --resume " + opt.run_dir.string() + ", e.g. a lower optim.lr)"
                  : "none (no epoch had ended)");
    files.log(msg);
    GRASP_RUNTIME_FAIL(msg);
  };
  ModelStateCopy state_before;  // with skip_nonfinite: the state a skipped step puts back

  RunSummary summary;
  model.train();
  fresh.started();  // from here a failure keeps the folder: its train.log says what happened
  for (; st.epoch < cfg.train.epochs; ++st.epoch, st.batch = 0) {
    const float lr = scheduled_lr(cfg.schedule, cfg.optim.lr, st.epoch, cfg.train.epochs);
    optimizer->set_lr(lr);
    // Batches of this epoch come from loader passes numbered epoch * 1024 + pass (deterministic).
    int pass = 0;
    loader.start_epoch(static_cast<uint64_t>(st.epoch) * 1024);
    data::Batch batch;
    for (int b = 0; b < st.batch; ++b) {  // resume inside an epoch: replay the same batch sequence
      if (loader.next(batch)) continue;
      loader.start_epoch(static_cast<uint64_t>(st.epoch) * 1024 + ++pass);
      loader.next(batch);
    }
    const auto epoch_start = Clock::now();
    const int first_batch = st.batch;
    const double seconds_before = st.seconds;
    const long images_before = st.images;
    while (st.batch < batches_per_epoch) {
      if (dp.any(opt.stop && opt.stop->load())) {  // a signal on any rank stops every rank here
        save("last");
        files.log("interrupted at epoch ", st.epoch + 1, " batch ", st.batch, "; saved ", last_ckpt.string());
        tell("train: interrupted; state saved to ", last_ckpt.string(), " (continue with --resume ",
             opt.run_dir.string(), ")");
        summary.interrupted = true;
        summary.epochs_done = st.epoch;
        summary.stopped_at_batch = st.batch;
        return summary;
      }
      if (!loader.next(batch)) {
        loader.start_epoch(static_cast<uint64_t>(st.epoch) * 1024 + ++pass);
        GRASP_CHECK(loader.next(batch), "train: the loader produced no batch");
      }
      const long step = static_cast<long>(st.epoch) * batches_per_epoch + st.batch + 1;  // global, from 1
      const StepFault fault = nonfinite_fault_at(step);  // crash tests only (common/fault.h)
      dp.begin_step(batch);
      if (skip_nonfinite) state_before.take(model, params);
      // Distributed: each rank's loss is its share of the global batch's (the objective divides by
      // the global batch's denominators), so the ranks' losses and gradients add up to the global ones.
      std::vector<double> global;
      if (dp.active()) {
        global = objective->loss_denominators(batch);
        dp.sum(global);
      }
      BatchLoss loss = objective->batch_loss(batch, dp.active() ? &global : nullptr);
      if (fault == StepFault::nan_loss) loss.total = loss.total * std::numeric_limits<float>::quiet_NaN();
      optimizer->zero_grad();
      double total = loss.total.item();
      dp.sum(total, loss.terms);  // the global batch's loss terms, on every rank
      // Checked: the loss, then (after backward) every value of every parameter gradient; both
      // global when distributed, so every rank takes the same decision.
      std::string nonfinite = nonfinite_in(total, loss.terms);
      if (nonfinite.empty()) {
        loss.total.backward();
        if (fault == StepFault::nan_gradient) poison_first_gradient(params);
        dp.reduce_gradients();
        nonfinite = nonfinite_in(params);
      }
      const bool applied = nonfinite.empty();
      if (!applied) {
        // Not applied: no optimizer update (Adam's moments and step count untouched), state put back.
        ++st.nonfinite_in_a_row;
        if (!skip_nonfinite || st.nonfinite_in_a_row >= cfg.train.max_nonfinite_in_a_row)
          stop_nonfinite(nonfinite, step, batch);
        optimizer->zero_grad();
        state_before.restore();
        ++st.nonfinite_skipped;
        files.log("skipped epoch ", st.epoch + 1, " batch ", st.batch + 1, " (global step ", step, "): non-finite ",
                  nonfinite, ", images ", batch.ids);
      } else {
        optimizer->step();
        st.nonfinite_in_a_row = 0;
        const double w = static_cast<double>(batch.global_n);
        for (size_t i = 0; i < st.sums.size(); ++i) st.sums[i] += loss.terms.at(i) * w;
        st.images += static_cast<long>(batch.global_n);
      }
      ++st.batch;
      hooks.after_step({st.epoch, st.batch, step, applied});
      const double elapsed = std::chrono::duration<double>(Clock::now() - epoch_start).count();
      st.seconds = seconds_before + elapsed;
      if (observer)
        observer->step({st.epoch, cfg.train.epochs, st.batch, batches_per_epoch, st.sums[0] / std::max<long>(st.images, 1),
                        (st.images - images_before) / std::max(elapsed, 1e-9), elapsed / std::max(st.batch - first_batch, 1)});
    }
    EpochMetrics m;
    m.epoch = st.epoch;
    m.step = optimizer->steps();
    m.lr = lr;
    const double n = static_cast<double>(std::max<long>(st.images, 1));
    for (size_t i = 0; i < schema.train.size(); ++i) m.values[schema.train[i].name] = st.sums[i] / n;
    if (skip_nonfinite) m.values[kNonfiniteSkipped.name] = st.nonfinite_skipped;
    if (dp.active()) m.values[kCollectiveSeconds.name] = dp.take_collective_seconds();
    m.seconds = st.seconds;
    m.images_per_s = st.images / std::max(st.seconds, 1e-9);
    bool improved = false;
    if (!val_idx.empty() && ((st.epoch + 1) % cfg.train.val_every == 0 || st.epoch + 1 == cfg.train.epochs)) {
      if (dp.writer()) {  // rank 0 validates; its decision is every rank's
        const Validation v = objective->validate(*dataset, val_idx);
        for (const auto& [k, x] : v.values) m.values[k] = x;
        improved = !st.has_best || v.score > st.best_score;
        if (improved) st.best_score = v.score;
      }
      improved = dp.from_writer(improved);
      if (!improved) ++st.stale_epochs;
    } else if (val_idx.empty()) {
      improved = true;  // no validation images: keep the latest as best
    }
    st.history.push_back(m);
    std::fill(st.sums.begin(), st.sums.end(), 0.0);
    st.images = 0;
    st.nonfinite_skipped = 0;
    st.seconds = 0;
    if (improved) {
      st.has_best = true;
      st.best_epoch = st.epoch;
      st.stale_epochs = 0;
    }
    files.write_metrics(schema, st.history, st.best_epoch);
    files.log("epoch ", st.epoch + 1, ": ", epoch_text(schema, m), improved ? " best" : "");
    hooks.after_epoch(st.epoch);
    const bool stop_early = cfg.train.early_stopping_patience > 0 && st.stale_epochs >= cfg.train.early_stopping_patience;
    ++st.epoch;  // the checkpoint records the next epoch to run
    st.batch = 0;
    if (improved) save("best");
    save("last");
    --st.epoch;
    bool go_on = true;
    if (observer)
      go_on = observer->epoch({st.epoch, cfg.train.epochs, metrics_row(schema, m), improved,
                               str_cat("epoch ", st.epoch + 1, "/", cfg.train.epochs, ": ", epoch_text(schema, m), " ",
                                       static_cast<int>(std::lround(m.images_per_s * 10)) / 10.0, " img/s",
                                       improved ? " *best*" : "")});
    if (!dp.from_writer(go_on) && st.epoch + 1 < cfg.train.epochs && !stop_early) {
      files.log("stopped by the caller after epoch ", st.epoch + 1, "; saved ", last_ckpt.string());
      tell("train: stopped after epoch ", st.epoch + 1, "; state saved to ", last_ckpt.string(), " (continue with --resume ",
           opt.run_dir.string(), ")");
      summary.interrupted = true;
      summary.epochs_done = st.epoch + 1;
      summary.best_epoch = st.best_epoch;
      return summary;
    }
    if (stop_early) {
      summary.early_stopped = true;
      files.log("early stop: no validation improvement for ", st.stale_epochs, " epochs");
      tell("train: early stop after epoch ", st.epoch + 1, " (no improvement for ", st.stale_epochs, " epochs)");
      ++st.epoch;
      break;
    }
  }
  summary.epochs_done = st.epoch;
  summary.best_epoch = st.best_epoch;
  if (st.best_epoch >= 0 && !st.history.empty()) {
    for (const auto& h : st.history)
      if (h.epoch == st.best_epoch) summary.best_values = h.values;
  }
  summary.validated = !val_idx.empty();

  // Final honest number: the best checkpoint on the test split.
  const fs::path best_ckpt = files.checkpoint("best");
  if (dp.writer() && !split.test.empty() && fs::exists(best_ckpt)) {
    const std::string label = select_on_test ? "best (selected on TEST: reference protocol)"
                              : val_idx.empty() ? "last epoch (no validation images)"
                                                : "best (selected on val)";
    const TestReport r = objective->test(best_ckpt, *dataset, split.test, label, files);
    summary.test_images = r.images;
    summary.test_correct = r.correct;
    summary.test_table = r.table;
    files.log("test: ", r.summary);
  }
  return summary;
}

}  // namespace grasp::train
