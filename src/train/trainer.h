// The training run: data, model, optimizer, schedule, validation, checkpoints, resume, run directory.
#pragma once
#include <atomic>
#include <filesystem>
#include <functional>
#include <map>
#include <string>

#include "train/config.h"
#include "train/hooks.h"
#include "train/process_group.h"
#include "train/run_observer.h"

namespace grasp::train {

struct RunOptions {
  std::filesystem::path run_dir;  // created if absent
  bool resume = false;            // continue from run_dir/checkpoints/last.safetensors
  // Told the run's status lines, each step's progress and each epoch's metrics, and asked after each
  // epoch whether to go on (train/run_observer.h; `grasp train`'s is TerminalProgress). Null: silent.
  RunObserver* observer = nullptr;
  // The processes that train together; null: ProcessGroup::world() (mpirun's ranks, or this process).
  ProcessGroup* group = nullptr;
  const std::atomic<bool>* stop = nullptr;  // set asynchronously (SIGINT/SIGTERM): finish the step, save, return
  // Called after every training step (applied, or skipped for a non-finite value) with the 0-based
  // epoch and the batches done in it (a hook: e.g. a test raising `stop` at a known batch inside an epoch).
  std::function<void(int epoch, int batches_done)> after_step;
  // More hooks (train/hooks.h), after the objective's own; their states resume with the run.
  std::vector<std::shared_ptr<TrainHook>> hooks;
};

struct RunSummary {
  int epochs_done = 0;
  int best_epoch = -1;          // 0-based epoch of the best checkpoint
  bool validated = false;       // false: no validation images, the last epoch is kept as best
  std::map<std::string, double> best_values;  // the best epoch's metrics (train/metrics.h names)
  int test_images = 0;
  int test_correct = -1;        // grasp objectives; -1 for the VQ-VAE
  bool interrupted = false;     // by `stop` or the observer: last.safetensors holds the state, --resume continues
  int stopped_at_batch = 0;     // when interrupted: batches done in the epoch it stopped in
  bool early_stopped = false;
  bool already_finished = false;  // --resume of a run that had been trained and tested: nothing done
  std::string test_table;       // Markdown table of the best checkpoint on the test split
};

// Runs (or resumes) training as configured (train.threads OpenMP threads and train.precision for the
// call only: both are put back when it returns or throws), for every objective (train/objective.h: grasp models,
// RGI-NNet, the VQ-VAE). Writes into run_dir: config.yaml (resolved),
// split.txt (train/test/labelled ids) and val_ids.txt, metrics.csv, train.log,
// checkpoints/{last,best}.safetensors (with optimizer state), curves.png, test_eval.{md,json},
// test_sheet.jpg; holds run_dir/.lock meanwhile (a second run on it throws, naming this one's pid).
// Throws RuntimeFailure when a write fails (naming the file and the errno text; the previous file
// is kept) and at a non-finite loss or gradient (train.on_nonfinite; the last checkpoint is kept).
RunSummary run_training(const TrainConfig& config, const RunOptions& options);

}  // namespace grasp::train
