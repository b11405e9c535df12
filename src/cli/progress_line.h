// A per-item progress line on stderr: rewritten in place on a terminal, one line per item in a log.
#pragma once
#include <unistd.h>

#include <cstdarg>
#include <cstdio>

namespace grasp::cli {

class ProgressLine {
 public:
  ProgressLine() : tty_(::isatty(STDERR_FILENO) != 0) {}
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;
  ~ProgressLine() { finish(); }

  // printf-style text of the current item.
  __attribute__((format(printf, 2, 3))) void show(const char* format, ...) {
    std::fputs(tty_ ? "\r" : "", stderr);
    va_list args;
    va_start(args, format);
    std::vfprintf(stderr, format, args);
    va_end(args);
    std::fputs(tty_ ? "   " : "\n", stderr);
    std::fflush(stderr);
    open_ = tty_;
  }

  // Ends an in-place line so that the next output starts on a fresh line.
  void finish() {
    if (open_) std::fputc('\n', stderr);
    open_ = false;
  }

 private:
  bool tty_;
  bool open_ = false;
};

}  // namespace grasp::cli
