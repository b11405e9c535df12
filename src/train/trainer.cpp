// The training loop with honest model selection, atomic checkpoints and exact resume.
#include "train/trainer.h"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "autograd/grad_mode.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "data/cornell.h"
#include "data/jacquard.h"
#include "data/loader.h"
#include "data/sample.h"
#include "data/split.h"
#include "eval/eval_run.h"
#include "eval/evaluator.h"
#include "eval/visualize.h"
#include "nn/checkpoint.h"
#include "nn/info.h"
#include "nn/loss.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"
#include "train/curves.h"

namespace grasp::train {

namespace {

using Clock = std::chrono::steady_clock;

std::unique_ptr<data::Dataset> open_dataset(const DataConfig& d) {
  if (d.dataset == "jacquard") {
    data::JacquardOptions o;
    o.depth = d.jacquard_depth == "stereo" ? data::JacquardDepth::kStereo : data::JacquardDepth::kPerfect;
    return std::make_unique<data::JacquardDataset>(d.root, o);
  }
  return std::make_unique<data::CornellDataset>(d.root);  // cornell and synthetic share the layout
}

data::InputChannels channels_for(int input_channels) {
  if (input_channels == 1) return data::InputChannels::kDepth;
  if (input_channels == 3) return data::InputChannels::kRgb;
  return data::InputChannels::kRgbd;
}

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

eval::EvalResult evaluate(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& indices,
                          const data::SampleOptions& sample_options, const EvalConfig& ec, const std::string& label,
                          const std::string& split, const eval::EvalImageCallback& on_image = {}) {
  eval::EvalRunOptions o;
  o.eval.detect.peaks.num_peaks = ec.top_k;
  o.eval.metric.iou_threshold = ec.iou_threshold;
  o.output_size = sample_options.output_size;
  o.batch_size = 8;
  o.channels = sample_options.channels;
  o.label = label;
  o.split = split;
  return eval::evaluate_model(model, dataset, indices, o, on_image);
}

// Mean grasp loss (cfg.loss) of the model in eval mode on the un-augmented validation samples: a
// continuous companion to the validation accuracy, which moves in steps of 1/n on n images.
double validation_loss(nn::GraspModel& model, const data::Dataset& dataset, const std::vector<size_t>& indices,
                       const data::SampleOptions& sample_options, const LossConfig& lc) {
  const bool was_training = model.is_training();
  model.eval();
  ag::NoGradGuard no_grad;
  double sum = 0;
  constexpr size_t kBatch = 8;
  for (size_t start = 0; start < indices.size(); start += kBatch) {
    const size_t n = std::min(kBatch, indices.size() - start);
    std::vector<float> xs, ts;
    int c = 0, size = 0;
    for (size_t i = 0; i < n; ++i) {
      data::Sample s = data::make_sample(dataset, indices[start + i], {}, sample_options);
      c = s.channels, size = s.size;
      xs.insert(xs.end(), s.input.begin(), s.input.end());
      ts.insert(ts.end(), s.target.begin(), s.target.end());
    }
    const int64_t N = static_cast<int64_t>(n);
    const ag::Tensor x = ag::Tensor::from_vector({N, c, size, size}, std::move(xs));  // [N, C, S, S]
    const ag::Tensor t = ag::Tensor::from_vector({N, 4, size, size}, std::move(ts));  // [N, 4, S, S]
    sum += nn::grasp_loss(model.forward(x), t, lc).total.item() * static_cast<double>(n);
  }
  if (was_training) model.train();
  return sum / static_cast<double>(std::max<size_t>(indices.size(), 1));
}

std::string metrics_csv(const std::vector<EpochMetrics>& history) {
  std::string s =
      "epoch,step,lr,loss,loss_pos,loss_cos,loss_sin,loss_width,val_accuracy,val_loss,val_images,images_per_s,seconds\n";
  char line[512];
  for (const auto& m : history) {
    std::snprintf(line, sizeof line, "%d,%ld,%.6g,%.6g,%.6g,%.6g,%.6g,%.6g,%s,%s,%d,%.3f,%.2f\n", m.epoch + 1, m.step,
                  m.lr, m.loss, m.loss_pos, m.loss_cos, m.loss_sin, m.loss_width,
                  m.val_accuracy < 0 ? "" : std::to_string(m.val_accuracy).c_str(),
                  m.val_loss < 0 ? "" : str_cat(m.val_loss).c_str(), m.val_images, m.images_per_s, m.seconds);
    s += line;
  }
  return s;
}

nlohmann::json to_json(const EpochMetrics& m) {
  return {{"epoch", m.epoch},          {"step", m.step},         {"lr", m.lr},
          {"loss", m.loss},            {"loss_pos", m.loss_pos}, {"loss_cos", m.loss_cos},
          {"loss_sin", m.loss_sin},    {"loss_width", m.loss_width}, {"val_accuracy", m.val_accuracy},
          {"val_loss", m.val_loss},
          {"val_images", m.val_images}, {"images_per_s", m.images_per_s}, {"seconds", m.seconds}};
}

EpochMetrics metrics_from_json(const nlohmann::json& j) {
  EpochMetrics m;
  m.epoch = j.at("epoch");
  m.step = j.at("step");
  m.lr = j.at("lr");
  m.loss = j.at("loss");
  m.loss_pos = j.at("loss_pos");
  m.loss_cos = j.at("loss_cos");
  m.loss_sin = j.at("loss_sin");
  m.loss_width = j.at("loss_width");
  m.val_accuracy = j.at("val_accuracy");
  m.val_loss = j.value("val_loss", -1.0);
  m.val_images = j.at("val_images");
  m.images_per_s = j.at("images_per_s");
  m.seconds = j.at("seconds");
  return m;
}

// Everything besides tensors that an exact resume needs.
struct LoopState {
  int epoch = 0;             // current (0-based) epoch
  int batch = 0;             // batches already done in it
  double sums[5] = {0, 0, 0, 0, 0};
  long images = 0;
  double seconds = 0;
  int best_epoch = -1;
  double best_val = -1;
  double best_val_loss = 1e300;  // tie-break between epochs of equal validation accuracy
  int stale_epochs = 0;
  std::vector<EpochMetrics> history;

  std::string to_json_text() const {
    nlohmann::json j = {{"epoch", epoch},        {"batch", batch},           {"sums", sums},
                        {"images", images},      {"seconds", seconds},       {"best_epoch", best_epoch},
                        {"best_val", best_val},  {"best_val_loss", best_val_loss}, {"stale_epochs", stale_epochs}};
    j["history"] = nlohmann::json::array();
    for (const auto& m : history) j["history"].push_back(to_json(m));
    return j.dump();
  }
  static LoopState from_json_text(const std::string& text, const std::string& source) {
    try {
      const auto j = nlohmann::json::parse(text);
      LoopState s;
      s.epoch = j.at("epoch");
      s.batch = j.at("batch");
      for (int i = 0; i < 5; ++i) s.sums[i] = j.at("sums").at(i);
      s.images = j.at("images");
      s.seconds = j.at("seconds");
      s.best_epoch = j.at("best_epoch");
      s.best_val = j.at("best_val");
      s.best_val_loss = j.value("best_val_loss", 1e300);
      s.stale_epochs = j.at("stale_epochs");
      for (const auto& m : j.at("history")) s.history.push_back(metrics_from_json(m));
      return s;
    } catch (const std::exception& e) {
      GRASP_FAIL(source, ": cannot resume: corrupt training state in the checkpoint metadata (", e.what(), ")");
    }
  }
};

class Log {
 public:
  explicit Log(const std::filesystem::path& path) : out_(path, std::ios::app) {}
  template <typename... A>
  void line(const A&... args) {
    const std::string s = str_cat(args...);
    out_ << s << "\n";
    out_.flush();
  }

 private:
  std::ofstream out_;
};

// "m:ss", or "h:mm:ss" from an hour on.
std::string clock_text(double seconds) {
  const long t = std::lround(std::max(seconds, 0.0));
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

// One terminal line, redrawn after every step: the epoch's bar, the running loss, the speed, and
// the time left in this epoch and (training steps only, at this speed) in the whole schedule; early
// stopping can end the run sooner, hence the "<=".
void draw_progress(bool enabled, int epoch, int epochs, int batch, int batches, double loss, double ips,
                   double seconds_per_batch) {
  if (!enabled) return;
  const int width = 24;
  const int filled = batches > 0 ? width * batch / batches : 0;
  std::string bar(filled, '#');
  bar.resize(width, '.');
  const double left_epoch = (batches - batch) * seconds_per_batch;
  const double left_run = left_epoch + static_cast<double>(epochs - epoch - 1) * batches * seconds_per_batch;
  std::fprintf(stderr, "\r  epoch %d/%d [%s] %d/%d loss %.4f %.1f img/s ETA %s, run <= %s   ", epoch + 1, epochs,
               bar.c_str(), batch, batches, loss, ips, clock_text(left_epoch).c_str(), clock_text(left_run).c_str());
  std::fflush(stderr);
}

}  // namespace

RunSummary run_training(const TrainConfig& cfg, const RunOptions& opt) {
  namespace fs = std::filesystem;
  GRASP_CHECK(!opt.run_dir.empty(), "train: no run directory given");
  const fs::path ckpt_dir = opt.run_dir / "checkpoints";
  const fs::path last_path = ckpt_dir / "last.safetensors", best_path = ckpt_dir / "best.safetensors";
  if (opt.resume) GRASP_CHECK(fs::exists(last_path), "train --resume: ", last_path.string(), " does not exist");
  fs::create_directories(ckpt_dir);
  // Half-written files of a run that was killed (its checkpoints are whole: written atomically).
  const int stale = remove_stale_temporaries(opt.run_dir) + remove_stale_temporaries(ckpt_dir);
  if (cfg.train.threads > 0) omp_set_num_threads(cfg.train.threads);
  Log log(opt.run_dir / "train.log");
  const bool tty = opt.progress && ::isatty(2);

  // Data and splits.
  auto dataset = open_dataset(cfg.data);
  const auto ids = dataset->ids();
  data::Split split = data::make_split(ids, cfg.data.split);
  std::vector<size_t> train_idx = data::select_labelled(ids, split.train, cfg.data.labels);
  std::vector<size_t> val_idx;
  const bool select_on_test = cfg.train.select_on == "test";
  if (select_on_test) val_idx = split.test;  // the reference protocol, labelled as such
  else carve_validation(train_idx, val_idx, cfg.data.val_fraction, cfg.data.val_seed);
  if (cfg.train.max_val_images > 0 && static_cast<int>(val_idx.size()) > cfg.train.max_val_images)
    val_idx.resize(static_cast<size_t>(cfg.train.max_val_images));
  GRASP_CHECK(!train_idx.empty(), "train: split '", cfg.data.split, "' with labels '", cfg.data.labels,
              "' leaves no training image");
  {
    data::Split fit = split;
    fit.train = train_idx;
    data::write_split_file(opt.run_dir / "split.txt", ids, fit);
    std::ostringstream v;
    v << "# validation images (" << (select_on_test ? "the TEST split: reference protocol" : "drawn from the training ids")
      << ")\n";
    for (size_t i : val_idx) v << ids[i] << "\n";
    const std::string text = v.str();
    write_file_atomic(opt.run_dir / "val_ids.txt", text.data(), text.size());
  }
  const std::string resolved = to_yaml(cfg);
  write_file_atomic(opt.run_dir / "config.yaml", resolved.data(), resolved.size());

  // Model and optimizer.
  nn::manual_seed(cfg.train.seed);
  auto model = nn::make_model(cfg.model);
  const nn::NamedTensors params = nn::trainable_parameters(*model);
  std::unique_ptr<nn::Optimizer> optimizer;
  if (cfg.optim.name == "sgd")
    optimizer = std::make_unique<nn::Sgd>(params, nn::SgdOptions{cfg.optim.lr, cfg.optim.momentum, cfg.optim.weight_decay});
  else
    optimizer = std::make_unique<nn::Adam>(
        params, nn::AdamOptions{cfg.optim.lr, cfg.optim.beta1, cfg.optim.beta2, cfg.optim.eps, cfg.optim.weight_decay});

  data::SampleOptions sample_options;
  sample_options.output_size = cfg.data.output_size;
  sample_options.channels = channels_for(cfg.model.input_channels);
  sample_options.target.quality =
      cfg.data.target_quality == "gaussian" ? data::TargetQuality::kGaussian : data::TargetQuality::kBox;
  sample_options.target.width_scale = cfg.data.target_width_scale;
  data::LoaderOptions lo;
  lo.batch_size = static_cast<size_t>(cfg.train.batch_size);
  lo.shuffle = true;
  lo.seed = cfg.train.seed;
  lo.augment = cfg.augment;
  lo.sample = sample_options;
  data::Loader loader(*dataset, train_idx, lo);
  const int passes_batches = static_cast<int>(loader.batches_per_epoch());
  const int batches_per_epoch = cfg.train.steps_per_epoch > 0 ? cfg.train.steps_per_epoch : passes_batches;

  LoopState st;
  if (opt.resume) {
    const auto meta = nn::read_checkpoint_meta(read_safetensors(last_path));
    GRASP_CHECK(meta.has_value(), last_path.string(), ": not a checkpoint written by grasp train");
    GRASP_CHECK(meta->model.arch == cfg.model.arch, last_path.string(), ": holds a '", meta->model.arch,
                "' model but the configuration asks for '", cfg.model.arch, "'");
    nn::load_weights(*model, last_path);
    nn::load_optimizer_state(last_path, *optimizer);
    st = LoopState::from_json_text(meta->extra_json, last_path.string());
    log.line("resumed from ", last_path.string(), " at epoch ", st.epoch + 1, ", batch ", st.batch, ", step ",
             optimizer->steps(), stale > 0 ? str_cat("; removed ", stale, " half-written temporary file(s)") : "");
  } else {
    log.line("run ", opt.run_dir.string(), ": ", cfg.model.arch, " (", nn::num_trainable_parameters(*model),
             " trainable parameters) on ", dataset->name(), " ", cfg.data.root, ": ", train_idx.size(), " train, ",
             val_idx.size(), select_on_test ? " validation = TEST split (reference protocol)" : " validation", ", ",
             split.test.size(), " test images");
  }
  std::fprintf(stderr, "train: %s, %zu train / %zu val / %zu test images, %d batches of %d per epoch, %d epochs\n",
               cfg.model.arch.c_str(), train_idx.size(), val_idx.size(), split.test.size(), batches_per_epoch,
               cfg.train.batch_size, cfg.train.epochs);

  auto save = [&](const fs::path& path) {
    nn::CheckpointMeta meta;
    meta.model = cfg.model;
    meta.step = optimizer->steps();
    meta.epoch = st.epoch;
    meta.config_yaml = resolved;
    meta.extra_json = st.to_json_text();
    nn::save_checkpoint(path, *model, optimizer.get(), meta);
  };

  RunSummary summary;
  model->train();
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
      if (opt.stop && opt.stop->load()) {
        save(last_path);
        if (tty) std::fprintf(stderr, "\n");
        log.line("interrupted at epoch ", st.epoch + 1, " batch ", st.batch, "; saved ", last_path.string());
        std::fprintf(stderr, "train: interrupted; state saved to %s (continue with --resume %s)\n", last_path.c_str(),
                     opt.run_dir.c_str());
        summary.interrupted = true;
        summary.epochs_done = st.epoch;
        return summary;
      }
      if (!loader.next(batch)) {
        loader.start_epoch(static_cast<uint64_t>(st.epoch) * 1024 + ++pass);
        GRASP_CHECK(loader.next(batch), "train: the loader produced no batch");
      }
      ag::Tensor x = ag::Tensor::from_vector(batch.input_shape(), std::move(batch.input));
      ag::Tensor t = ag::Tensor::from_vector(batch.target_shape(), std::move(batch.target));
      nn::GraspLoss loss = nn::grasp_loss(model->forward(x), t, cfg.loss);
      GRASP_CHECK(std::isfinite(loss.total.item()), "train: the loss became ", loss.total.item(), " at epoch ",
                  st.epoch + 1, ", batch ", st.batch + 1, " (try a lower optim.lr)");
      optimizer->zero_grad();
      loss.total.backward();
      optimizer->step();
      const double w = static_cast<double>(batch.n);
      st.sums[0] += loss.total.item() * w;
      st.sums[1] += loss.pos.item() * w;
      st.sums[2] += loss.cos.item() * w;
      st.sums[3] += loss.sin.item() * w;
      st.sums[4] += loss.width.item() * w;
      st.images += static_cast<long>(batch.n);
      ++st.batch;
      const double elapsed = std::chrono::duration<double>(Clock::now() - epoch_start).count();
      st.seconds = seconds_before + elapsed;
      const double ips = (st.images - images_before) / std::max(elapsed, 1e-9);
      const int batches_now = st.batch - first_batch;  // steps taken by this process in this epoch
      draw_progress(tty, st.epoch, cfg.train.epochs, st.batch, batches_per_epoch, st.sums[0] / std::max<long>(st.images, 1),
                    ips, elapsed / std::max(batches_now, 1));
    }
    if (tty) std::fprintf(stderr, "\n");
    EpochMetrics m;
    m.epoch = st.epoch;
    m.step = optimizer->steps();
    m.lr = lr;
    const double n = static_cast<double>(std::max<long>(st.images, 1));
    m.loss = st.sums[0] / n;
    m.loss_pos = st.sums[1] / n;
    m.loss_cos = st.sums[2] / n;
    m.loss_sin = st.sums[3] / n;
    m.loss_width = st.sums[4] / n;
    m.seconds = st.seconds;
    m.images_per_s = st.images / std::max(st.seconds, 1e-9);
    bool improved = false;
    if (!val_idx.empty() && ((st.epoch + 1) % cfg.train.val_every == 0 || st.epoch + 1 == cfg.train.epochs)) {
      const auto r = evaluate(*model, *dataset, val_idx, sample_options, cfg.eval, "val", "val");
      m.val_accuracy = r.accuracy();
      m.val_images = r.images();
      m.val_loss = validation_loss(*model, *dataset, val_idx, sample_options, cfg.loss);
      // Better accuracy, or the same accuracy at a lower validation loss (on a few validation
      // images the accuracy moves in large steps and ties are common); or only the loss.
      improved = cfg.train.select_metric == "loss"
                     ? m.val_loss < st.best_val_loss
                     : m.val_accuracy > st.best_val || (m.val_accuracy == st.best_val && m.val_loss < st.best_val_loss);
    } else if (val_idx.empty()) {
      improved = true;  // no validation images: keep the latest as best
    }
    st.history.push_back(m);
    std::fill(std::begin(st.sums), std::end(st.sums), 0.0);
    st.images = 0;
    st.seconds = 0;
    if (improved) {
      st.best_val = m.val_accuracy;
      st.best_val_loss = m.val_loss;
      st.best_epoch = st.epoch;
      st.stale_epochs = 0;
    } else if (m.val_accuracy >= 0) {
      ++st.stale_epochs;
    }
    const std::string csv = metrics_csv(st.history);
    write_file_atomic(opt.run_dir / "metrics.csv", csv.data(), csv.size());
    draw_curves(st.history, opt.run_dir / "curves.png", st.best_epoch);
    std::fprintf(stderr, "epoch %d/%d: loss %.4f (pos %.4f cos %.4f sin %.4f width %.4f) lr %.2g %s%.1f img/s%s\n",
                 st.epoch + 1, cfg.train.epochs, m.loss, m.loss_pos, m.loss_cos, m.loss_sin, m.loss_width, m.lr,
                 m.val_accuracy >= 0
                     ? str_cat("val ", m.val_accuracy * 100, "% loss ", m.val_loss, " (", m.val_images, " images) ").c_str()
                     : "",
                 m.images_per_s, improved ? " *best*" : "");
    log.line("epoch ", st.epoch + 1, ": loss ", m.loss, " val ", m.val_accuracy, " val_loss ", m.val_loss,
             improved ? " best" : "");
    const bool stop_early = cfg.train.early_stopping_patience > 0 && st.stale_epochs >= cfg.train.early_stopping_patience;
    ++st.epoch;  // the checkpoint records the next epoch to run
    st.batch = 0;
    if (improved) save(best_path);
    save(last_path);
    --st.epoch;
    if (stop_early) {
      summary.early_stopped = true;
      log.line("early stop: no validation improvement for ", st.stale_epochs, " epochs");
      std::fprintf(stderr, "train: early stop after epoch %d (no improvement for %d epochs)\n", st.epoch + 1,
                   st.stale_epochs);
      ++st.epoch;
      break;
    }
  }
  summary.epochs_done = st.epoch;
  summary.best_epoch = st.best_epoch;
  summary.best_val_accuracy = st.best_val;

  // Final honest number: the best checkpoint on the test split.
  if (!split.test.empty() && fs::exists(best_path)) {
    auto best = nn::load_model(best_path);
    const std::string label = select_on_test ? "best (selected on TEST: reference protocol)" : "best (selected on val)";
    eval::ContactSheet sheet;
    auto r = evaluate(*best, *dataset, split.test, sample_options, cfg.eval, label, cfg.data.split,
                      [&](const eval::EvalImageEvent& e) {
                        sheet.add(e.sample.rgb, e.sample.gt, e.result.grasps, e.result.success, e.sample.id,
                                  e.result.max_iou);
                      });
    summary.test_images = r.images();
    summary.test_correct = r.correct();
    summary.test_table = eval::markdown_table({r});
    const std::string md = "# Test accuracy of " + best_path.string() + "\n\n" + summary.test_table;
    write_file_atomic(opt.run_dir / "test_eval.md", md.data(), md.size());
    eval::write_json(opt.run_dir / "test_eval.json", {r});
    eval::write_image(opt.run_dir / "test_sheet.jpg", sheet.render(label + " on " + cfg.data.split));
    log.line("test: ", r.correct(), "/", r.images(), " (", label, ")");
  }
  return summary;
}

}  // namespace grasp::train
