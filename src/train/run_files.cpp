// Run-directory files and train.log of a training run.
#include "train/run_files.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "common/safetensors.h"
#include "eval/visualize.h"
#include "train/curves.h"

namespace grasp::train {

namespace {

// The pid written in a lock file by its holder ("?" while it has not written it yet).
std::string holder_pid(int fd) {
  char buf[32] = {};
  const ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
  std::string pid = n > 0 ? std::string(buf, static_cast<size_t>(n)) : "";
  while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
  return pid.empty() ? "?" : pid;
}

// run_dir/.lock held with flock for the run's life, this process's pid inside.
int lock_run_dir(const std::filesystem::path& dir) {
  const std::filesystem::path lock = dir / ".lock";
  const int fd = ::open(lock.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  GRASP_RUNTIME_CHECK(fd >= 0, "train: cannot open ", lock.string(), ": ", std::strerror(errno));
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int err = errno;
    const std::string pid = err == EWOULDBLOCK ? holder_pid(fd) : "";
    ::close(fd);
    if (err == EWOULDBLOCK)
      GRASP_RUNTIME_FAIL("train: ", dir.string(), " is in use by another grasp train, pid ", pid, " (it holds ",
                         lock.string(), "); wait for it to end or stop it first");
    GRASP_RUNTIME_FAIL("train: cannot lock ", lock.string(), ": ", std::strerror(err));
  }
  const std::string pid = std::to_string(::getpid()) + "\n";
  if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != static_cast<ssize_t>(pid.size())) {
    const int err = errno;
    ::close(fd);
    GRASP_RUNTIME_FAIL("train: cannot write ", lock.string(), ": ", std::strerror(err));
  }
  return fd;
}

}  // namespace

RunFiles::RunFiles(std::filesystem::path run_dir, bool writes) : dir_(std::move(run_dir)), writes_(writes) {
  GRASP_CHECK(!dir_.empty(), "train: no run directory given");
  if (!writes_) return;
  std::filesystem::create_directories(dir_);
  lock_fd_ = lock_run_dir(dir_);  // before anything in the directory is touched
  try {
    std::filesystem::create_directories(dir_ / "checkpoints");
    stale_ = remove_stale_temporaries(dir_) + remove_stale_temporaries(dir_ / "checkpoints");
    const std::filesystem::path log = dir_ / "train.log";
    log_fd_ = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC, 0644);
    GRASP_RUNTIME_CHECK(log_fd_ >= 0, "cannot write ", log.string(), ": ", std::strerror(errno));
  } catch (...) {
    ::close(lock_fd_);
    throw;
  }
}

RunFiles::~RunFiles() {
  if (log_fd_ >= 0) ::close(log_fd_);
  if (lock_fd_ >= 0) ::close(lock_fd_);  // releases the lock (the file stays: unlinking it would race a new holder)
}

void RunFiles::append_log(const std::string& line) {
  if (!writes_) return;
  const std::filesystem::path log = dir_ / "train.log";
  const off_t before = ::lseek(log_fd_, 0, SEEK_END);
  if (const int err = write_with_fault_point(log_fd_, log, line.data(), line.size())) {
    // The partial line is cut off again (best effort: the write's error is the one reported).
    const bool cut = before >= 0 && ::ftruncate(log_fd_, before) == 0;
    (void)cut;
    GRASP_RUNTIME_FAIL("cannot write ", log.string(), ": ", std::strerror(err), " (its previous lines are kept)");
  }
}

void RunFiles::write_text(const std::string& name, const std::string& text) const {
  if (!writes_) return;
  write_file_atomic(dir_ / name, text.data(), text.size());
}

void RunFiles::write_image(const std::string& name, const cv::Mat& bgr) const {
  if (writes_) eval::write_image(dir_ / name, bgr);
}

void RunFiles::write_metrics(const MetricSchema& schema, const std::vector<EpochMetrics>& history, int best_epoch) const {
  if (!writes_) return;
  write_text("metrics.csv", metrics_csv(schema, history));
  draw_curves(schema, history, dir_ / "curves.png", best_epoch);
}

void RunFiles::save_checkpoint(const std::string& name, const nn::Module& model, const nn::Optimizer* optimizer,
                               const nn::CheckpointMeta& meta,
                               const std::map<std::string, StoredTensor>* training_state) const {
  if (writes_) nn::save_checkpoint(checkpoint(name), model, optimizer, meta, training_state);
}

}  // namespace grasp::train
