// What a training run tells whoever watches it (the CLI's terminal lines, Python's callback):
// status lines, each step's progress, each epoch's metrics, and whether to go on after an epoch.
#pragma once
#include <string>
#include <utility>
#include <vector>

#include "train/metrics.h"

namespace grasp::train {

// After every training step.
struct StepProgress {
  int epoch = 0, epochs = 0;    // 0-based epoch, of the scheduled ones
  int batch = 0, batches = 0;   // batches done in this epoch, of
  double loss = 0;              // the epoch's running mean of the optimised loss
  double images_per_s = 0;      // in this epoch so far
  double seconds_per_batch = 0; // in this epoch so far
};

// After every epoch, once its metrics.csv row and its checkpoints are written.
struct EpochReport {
  int epoch = 0, epochs = 0;    // 0-based epoch, of the scheduled ones
  std::vector<std::pair<std::string, double>> row;  // metrics.csv's columns of this epoch (metrics_row)
  bool best = false;            // this epoch is now checkpoints/best.safetensors
  std::string text;             // the line `grasp train` prints for it
};

class RunObserver {
 public:
  virtual ~RunObserver() = default;
  // A status line: the run's shape, a resume, a warning, an interruption, an early stop.
  virtual void message(const std::string& /*line*/) {}
  virtual void step(const StepProgress&) {}
  // false stops the run after this epoch as a signal would (last.safetensors is written: --resume
  // continues it); ignored after the last epoch (the run then ends with its test as usual).
  virtual bool epoch(const EpochReport&) { return true; }
};

// `grasp train`'s observer: every line on stderr, and (with `bar`, when stderr is a terminal) a
// progress bar redrawn in place with the running loss, the speed and the time left.
class TerminalProgress final : public RunObserver {
 public:
  explicit TerminalProgress(bool bar);
  ~TerminalProgress() override;  // ends an open bar (e.g. when the run throws)
  TerminalProgress(const TerminalProgress&) = delete;
  TerminalProgress& operator=(const TerminalProgress&) = delete;

  void message(const std::string& line) override;
  void step(const StepProgress& p) override;
  bool epoch(const EpochReport& r) override;

 private:
  void end_bar();
  bool tty_ = false, bar_open_ = false;
};

// "m:ss", or "h:mm:ss" from an hour on.
std::string clock_text(double seconds);

}  // namespace grasp::train
