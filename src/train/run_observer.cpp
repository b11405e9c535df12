// The terminal's view of a training run: status lines and the in-place progress bar on stderr.
#include "train/run_observer.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace grasp::train {

std::string clock_text(double seconds) {
  const long t = std::lround(std::max(seconds, 0.0));
  char buf[32];
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, t / 60 % 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%ld:%02ld", t / 60, t % 60);
  return buf;
}

TerminalProgress::TerminalProgress(bool bar) : tty_(bar && ::isatty(2) != 0) {}

TerminalProgress::~TerminalProgress() { end_bar(); }

void TerminalProgress::end_bar() {
  if (bar_open_) std::fprintf(stderr, "\n");
  bar_open_ = false;
}

void TerminalProgress::message(const std::string& line) {
  end_bar();
  std::fprintf(stderr, "%s\n", line.c_str());
}

void TerminalProgress::step(const StepProgress& p) {
  if (!tty_) return;
  const int width = 24;
  const int filled = p.batches > 0 ? width * p.batch / p.batches : 0;
  std::string bar(static_cast<size_t>(filled), '#');
  bar.resize(width, '.');
  const double left_epoch = (p.batches - p.batch) * p.seconds_per_batch;
  const double left_run = left_epoch + static_cast<double>(p.epochs - p.epoch - 1) * p.batches * p.seconds_per_batch;
  std::fprintf(stderr, "\r  epoch %d/%d [%s] %d/%d loss %.4f %.1f img/s ETA %s, run <= %s   ", p.epoch + 1, p.epochs,
               bar.c_str(), p.batch, p.batches, p.loss, p.images_per_s, clock_text(left_epoch).c_str(),
               clock_text(left_run).c_str());
  std::fflush(stderr);
  bar_open_ = true;
}

bool TerminalProgress::epoch(const EpochReport& r) {
  message(r.text);
  return true;
}

}  // namespace grasp::train
