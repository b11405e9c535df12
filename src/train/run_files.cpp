// Run-directory files, train.log and terminal output of a training run.
#include "train/run_files.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>

#include "common/safetensors.h"
#include "eval/visualize.h"
#include "train/curves.h"

namespace grasp::train {

std::string clock_text(double seconds) {
  const long t = std::lround(std::max(seconds, 0.0));
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

RunFiles::RunFiles(std::filesystem::path run_dir, bool progress) : dir_(std::move(run_dir)) {
  GRASP_CHECK(!dir_.empty(), "train: no run directory given");
  std::filesystem::create_directories(dir_ / "checkpoints");
  stale_ = remove_stale_temporaries(dir_) + remove_stale_temporaries(dir_ / "checkpoints");
  tty_ = progress && ::isatty(2);
  log_.open(dir_ / "train.log", std::ios::app);
  GRASP_CHECK(log_.good(), "train: cannot write ", (dir_ / "train.log").string());
}

void RunFiles::progress(int epoch, int epochs, int batch, int batches, double loss, double ips,
                        double seconds_per_batch) {
  if (!tty_) return;
  const int width = 24;
  const int filled = batches > 0 ? width * batch / batches : 0;
  std::string bar(filled, '#');
  bar.resize(width, '.');
  const double left_epoch = (batches - batch) * seconds_per_batch;
  const double left_run = left_epoch + static_cast<double>(epochs - epoch - 1) * batches * seconds_per_batch;
  std::fprintf(stderr, "\r  epoch %d/%d [%s] %d/%d loss %.4f %.1f img/s ETA %s, run <= %s   ", epoch + 1, epochs,
               bar.c_str(), batch, batches, loss, ips, clock_text(left_epoch).c_str(), clock_text(left_run).c_str());
  std::fflush(stderr);
  bar_open_ = true;
}

void RunFiles::end_progress() {
  if (bar_open_) std::fprintf(stderr, "\n");
  bar_open_ = false;
}

void RunFiles::write_text(const std::string& name, const std::string& text) const {
  write_file_atomic(dir_ / name, text.data(), text.size());
}

void RunFiles::write_image(const std::string& name, const cv::Mat& bgr) const { eval::write_image(dir_ / name, bgr); }

void RunFiles::write_metrics(const MetricSchema& schema, const std::vector<EpochMetrics>& history, int best_epoch) const {
  write_text("metrics.csv", metrics_csv(schema, history));
  draw_curves(schema, history, dir_ / "curves.png", best_epoch);
}

void RunFiles::save_checkpoint(const std::string& name, const nn::Module& model, const nn::Optimizer* optimizer,
                               const nn::CheckpointMeta& meta) const {
  nn::save_checkpoint(checkpoint(name), model, optimizer, meta);
}

}  // namespace grasp::train
