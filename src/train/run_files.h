// The one owner of a run's outputs: every file of the run directory and train.log.
#pragma once
#include <filesystem>
#include <fstream>
#include <string>

#include <opencv2/core.hpp>

#include "common/check.h"
#include "nn/checkpoint.h"
#include "train/metrics.h"

namespace grasp::train {

class RunFiles {
 public:
  // Locks run_dir for this object's life (run_dir/.lock, flock: a second RunFiles on it, in any
  // process, throws RuntimeFailure naming the holder's pid; a killed holder's lock is released by
  // the kernel). Then creates run_dir/checkpoints and removes the half-written temporaries of a
  // killed run (stale_temporaries() counts them).
  // writes = false (the ranks but rank 0 of a data-parallel run): touches nothing.
  explicit RunFiles(std::filesystem::path run_dir, bool writes = true);
  ~RunFiles();
  RunFiles(const RunFiles&) = delete;
  RunFiles& operator=(const RunFiles&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  std::filesystem::path checkpoint(const std::string& name) const { return dir_ / "checkpoints" / (name + ".safetensors"); }
  int stale_temporaries() const { return stale_; }

  // One line appended to train.log (one write; a failed one is undone and throws RuntimeFailure).
  template <typename... A>
  void log(const A&... args) {
    append_log(str_cat(args...) + "\n");
  }
  // Files of the run directory, each written atomically (temporary, fsync, rename).
  void write_text(const std::string& name, const std::string& text) const;
  void write_image(const std::string& name, const cv::Mat& bgr) const;
  void write_metrics(const MetricSchema& schema, const std::vector<EpochMetrics>& history, int best_epoch) const;
  // The checkpoint run_dir/checkpoints/NAME.safetensors (nn::save_checkpoint stamps the grasp version).
  void save_checkpoint(const std::string& name, const nn::Module& model, const nn::Optimizer* optimizer,
                       const nn::CheckpointMeta& meta,
                       const std::map<std::string, StoredTensor>* training_state = nullptr) const;

 private:
  void append_log(const std::string& line);

  std::filesystem::path dir_;
  int stale_ = 0;
  bool writes_ = true;
  int lock_fd_ = -1, log_fd_ = -1;
};

}  // namespace grasp::train
