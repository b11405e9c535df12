// The training run: data, model, optimizer, schedule, validation, checkpoints, resume, run directory.
#pragma once
#include <atomic>
#include <filesystem>
#include <string>

#include "train/config.h"

namespace grasp::train {

struct RunOptions {
  std::filesystem::path run_dir;  // created if absent
  bool resume = false;            // continue from run_dir/checkpoints/last.safetensors
  bool progress = true;           // progress bar on stderr (only drawn when stderr is a TTY)
  const std::atomic<bool>* stop = nullptr;  // set asynchronously (SIGINT/SIGTERM): finish the step, save, return
};

struct RunSummary {
  int epochs_done = 0;
  int best_epoch = -1;          // 0-based epoch of the best checkpoint
  double best_val_accuracy = 0;
  int test_images = 0, test_correct = 0;
  bool interrupted = false;
  bool early_stopped = false;
  std::string test_table;       // Markdown accuracy table of the best checkpoint on the test split
};

// Runs (or resumes) training as configured. Writes into run_dir: config.yaml (resolved),
// split.txt (train/test/labelled ids) and val_ids.txt, metrics.csv, train.log,
// checkpoints/{last,best}.safetensors (with optimizer state), curves.png, test_eval.{md,json}.
RunSummary run_training(const TrainConfig& config, const RunOptions& options);

}  // namespace grasp::train
