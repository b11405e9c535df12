// `grasp train` killed half-way through a checkpoint write or at random steps, stopped by SIGINT/SIGTERM,
// hitting a full disk, or started twice on one run directory: the run directory stays loadable and
// --resume gives the losses of an uninterrupted run.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <numeric>
#include <opencv2/imgcodecs.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "support/cli_run.h"
#include "support/run_dir.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;
using grasp::testing::Scratch;
using grasp::testing::losses_of;
using grasp::testing::slurp;

// Six synthetic 64 px scenes and a tiny GI-NNet config over them (`epochs` epochs of 3 steps; one
// thread: several times faster than all cores when the machine is busy).
fs::path tiny_setup(const Scratch& s, int epochs) {
  const fs::path data = s.dir / "data", cfg = s.dir / "tiny.yaml";
  if (!fs::exists(data)) {
    EXPECT_EQ(grasp::testing::run_grasp(s, "synth --out " + data.string() + " --n 6 --seed 3").code, 0);
  }
  std::ofstream(cfg) << "model: {arch: ginnet, channel_size: 4}\n"
                        "data: {root: '" << data.string() << "', dataset: synthetic, output_size: 64, val_fraction: 0.25}\n"
                        "train: {epochs: " << epochs << ", batch_size: 2, steps_per_epoch: 3, seed: 1, threads: 1}\n";
  return cfg;
}

int rows_of(const fs::path& run) { return static_cast<int>(grasp::testing::metrics_rows(run).size()); }

// The epoch a checkpoint will continue from; it fails the test if the file does not load whole.
int64_t checkpoint_epoch(const fs::path& path) {
  grasp::nn::CheckpointMeta meta;
  grasp::nn::load_model(path, {}, &meta);  // strict: every tensor read back
  return meta.epoch;
}

std::vector<fs::path> temporaries_in(const fs::path& dir) {
  std::vector<fs::path> found;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().find(".tmp") != std::string::npos) found.push_back(e.path());
  return found;
}

// `grasp ARGS...` started in the background, stdout and stderr to files in `s`.
pid_t spawn_grasp(const Scratch& s, const std::vector<std::string>& args) {
  std::vector<std::string> argv = {GRASP_BINARY};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> c_argv;
  for (auto& a : argv) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, (s.dir / "bg_stdout.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, 2, (s.dir / "bg_stderr.txt").c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, c_argv[0], &actions, nullptr, c_argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  EXPECT_EQ(rc, 0) << "posix_spawn " << GRASP_BINARY;
  return rc == 0 ? pid : -1;
}

}  // namespace

TEST(TrainCrash, AKillHalfWayThroughAWriteLeavesThePreviousFileAndTheRunResumesExactly) {
  const Scratch s("train_crash");
  const fs::path cfg = tiny_setup(s, 3);
  const fs::path whole = s.dir / "whole";
  const CliRun ref = grasp::testing::run_grasp(s, "train " + cfg.string() + " --quiet --out " + whole.string());
  ASSERT_EQ(ref.code, 0) << ref.err;
  ASSERT_EQ(rows_of(whole), 3);

  struct Fault {
    std::string file;  // killed while writing this file ...
    int nth;           // ... for the nth time (at the end of epoch nth)
    std::string dir;   // where it lives in the run directory
  };
  for (const Fault& f : {Fault{"last.safetensors", 2, "checkpoints"}, Fault{"metrics.csv", 3, "."},
                       Fault{"curves.png", 2, "."}}) {
    SCOPED_TRACE(f.file + ":" + std::to_string(f.nth));
    const fs::path run = s.dir / ("killed_" + f.file);
    const CliRun killed = grasp::testing::run_command(s, "GRASP_FAULT=" + f.file + ":" + std::to_string(f.nth) + " " +
                                                             GRASP_BINARY + " train " + cfg.string() + " --quiet --out " +
                                                             run.string());
    // Killed by SIGKILL: the shell reports 128 + 9, or the process did not exit normally.
    EXPECT_TRUE(killed.code == 137 || killed.code == -1) << killed.code << "\n" << killed.err;
    // The last checkpoint is the one of the epoch before, whole, and metrics.csv has that epoch's rows.
    EXPECT_EQ(checkpoint_epoch(run / "checkpoints" / "last.safetensors"), f.nth - 1);
    checkpoint_epoch(run / "checkpoints" / "best.safetensors");
    EXPECT_EQ(rows_of(run), f.file == "metrics.csv" ? f.nth - 1 : f.nth);
    // The kill came half-way through the write: beside the untouched target, a partial temporary.
    const auto temps = temporaries_in(run / f.dir);
    EXPECT_EQ(temps.size(), 1u) << "expected the half-written temporary of " << f.file;
    for (const fs::path& t : temps) {
      EXPECT_EQ(t.filename().string().rfind(f.file + ".tmp", 0), 0u) << t;
      EXPECT_LT(fs::file_size(t), fs::file_size(whole / f.dir / f.file)) << t;
    }

    const CliRun resumed = grasp::testing::run_grasp(s, "train --resume " + run.string() + " --quiet");
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_EQ(losses_of(run), losses_of(whole));
    EXPECT_TRUE(temporaries_in(run).empty() && temporaries_in(run / "checkpoints").empty());
    EXPECT_NE(slurp(run / "train.log").find("removed 1 half-written temporary file"), std::string::npos)
        << slurp(run / "train.log");
  }

  // A malformed GRASP_FAULT is an error that names it, not a silently ignored setting.
  const CliRun bad = grasp::testing::run_command(
      s, std::string("GRASP_FAULT=last.safetensors ") + GRASP_BINARY + " train " + cfg.string() + " --quiet --out " +
             (s.dir / "bad").string());
  EXPECT_NE(bad.code, 0);
  EXPECT_NE(bad.err.find("GRASP_FAULT: expected FILENAME:N"), std::string::npos) << bad.err;
}

TEST(TrainCrash, SigintAndSigtermSaveTheStateExitCleanlyAndResumeExactly) {
  const Scratch s("train_signal");
  const fs::path cfg = tiny_setup(s, 100000);  // far more epochs than it will run
  for (int sig : {SIGINT, SIGTERM}) {
    SCOPED_TRACE(strsignal(sig));
    const fs::path run = s.dir / ("signalled_" + std::to_string(sig));
    const pid_t pid = spawn_grasp(s, {"train", cfg.string(), "--quiet", "--out", run.string()});
    ASSERT_GT(pid, 0);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
    while (rows_of(run) < 2 && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    ::kill(pid, sig);
    int status = 0;
    ASSERT_EQ(::waitpid(pid, &status, 0), pid);
    ASSERT_TRUE(WIFEXITED(status)) << "the signal must be handled, not kill the process";
    EXPECT_EQ(WEXITSTATUS(status), 130);
    EXPECT_NE(slurp(s.dir / "bg_stderr.txt").find("train: interrupted; state saved"), std::string::npos)
        << slurp(s.dir / "bg_stderr.txt");

    // The saved state is whole; resuming to two epochs past it matches a run that was never stopped.
    const int64_t next = checkpoint_epoch(run / "checkpoints" / "last.safetensors");
    ASSERT_GE(next, 1);
    const std::string epochs = std::to_string(next + 2);
    const CliRun resumed =
        grasp::testing::run_grasp(s, "train --resume " + run.string() + " --quiet --set train.epochs=" + epochs);
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    const fs::path whole = s.dir / ("whole_" + std::to_string(sig));
    const CliRun ref = grasp::testing::run_grasp(
        s, "train " + cfg.string() + " --quiet --set train.epochs=" + epochs + " --out " + whole.string());
    ASSERT_EQ(ref.code, 0) << ref.err;
    EXPECT_EQ(rows_of(run), next + 2);
    EXPECT_EQ(losses_of(run), losses_of(whole));
  }
}

namespace {

// Lines of a text (a last line without its newline counts as one).
int lines_in(const std::string& text) {
  return static_cast<int>(std::count(text.begin(), text.end(), '\n')) + (!text.empty() && text.back() != '\n');
}

// The "grasp: error: ..." lines of a command's stderr (its progress lines left out).
std::vector<std::string> error_lines(const std::string& err) {
  std::vector<std::string> found;
  std::stringstream in(err);
  for (std::string line; std::getline(in, line);)
    if (line.rfind("grasp: error: ", 0) == 0) found.push_back(line);
  return found;
}

}  // namespace

// A full disk while writing a checkpoint, metrics.csv, curves.png or train.log (GRASP_FAULT=F:N:enospc):
// exit code 3, one line naming the file and the errno text, the previous file whole, no temporary
// left, and --resume continues to the losses of an uninterrupted run.
TEST(TrainCrash, ADiskFullWriteStopsWithOneLineNamingTheFileAndKeepsThePreviousOne) {
  const Scratch s("train_enospc");
  const fs::path cfg = tiny_setup(s, 3);
  const fs::path whole = s.dir / "whole";
  ASSERT_EQ(grasp::testing::run_grasp(s, "train " + cfg.string() + " --quiet --out " + whole.string()).code, 0);

  struct Fault {
    std::string file;  // the nth write of this file fails (train.log: its nth line)
    int nth;
    std::string dir;
  };
  for (const Fault& f : {Fault{"last.safetensors", 2, "checkpoints"}, Fault{"metrics.csv", 2, "."},
                       Fault{"curves.png", 2, "."}, Fault{"train.log", 4, "."}}) {
    SCOPED_TRACE(f.file + ":" + std::to_string(f.nth));
    const fs::path run = s.dir / ("full_" + f.file);
    const fs::path target = run / f.dir / f.file;
    const CliRun failed = grasp::testing::run_command(
        s, "GRASP_FAULT=" + f.file + ":" + std::to_string(f.nth) + ":enospc " + GRASP_BINARY + " train " + cfg.string() +
               " --quiet --out " + run.string());
    EXPECT_EQ(failed.code, 3) << failed.err;
    const std::vector<std::string> errors = error_lines(failed.err);
    ASSERT_EQ(errors.size(), 1u) << failed.err;
    EXPECT_EQ(errors[0].rfind("grasp: error: cannot write " + target.lexically_normal().string() +
                                  ": No space left on device",
                              0),
              0u)
        << errors[0];
    EXPECT_TRUE(temporaries_in(run).empty() && temporaries_in(run / "checkpoints").empty());
    // Written at the end of each epoch: metrics.csv, curves.png, best, last; train.log's lines are
    // "run ...", the warning about 2 validation images, "epoch 1: ...", then "epoch 2: ..." (the
    // fourth, which fails).
    const int64_t last_epoch = checkpoint_epoch(run / "checkpoints" / "last.safetensors");
    if (f.file == "last.safetensors") {
      EXPECT_EQ(last_epoch, 1);
    } else if (f.file == "metrics.csv") {
      EXPECT_EQ(rows_of(run), 1);
    } else if (f.file == "curves.png") {
      EXPECT_FALSE(cv::imread(target.string()).empty()) << "epoch 1's curves, whole";
    } else {
      const std::string log = slurp(target);
      EXPECT_EQ(lines_in(log), 3) << log;
      EXPECT_EQ(log.back(), '\n') << "no partial line: " << log;
    }

    const CliRun resumed = grasp::testing::run_grasp(s, "train --resume " + run.string() + " --quiet");
    ASSERT_EQ(resumed.code, 0) << resumed.err;
    EXPECT_EQ(losses_of(run), losses_of(whole));
  }
}

// Two `grasp train` on one run directory: the second (a --resume or a fresh --out) refuses with one
// line naming the holder's pid. Killed with SIGKILL, the holder leaves run/.lock behind, and that
// stale lock does not block --resume (the kernel releases a dead process's flock).
TEST(TrainCrash, ASecondTrainOnARunIsRefusedAndAKilledHoldersLockDoesNotBlockResume) {
  const Scratch s("train_lock");
  const fs::path cfg = tiny_setup(s, 100000);
  const fs::path run = s.dir / "run";
  const pid_t pid = spawn_grasp(s, {"train", cfg.string(), "--quiet", "--out", run.string()});
  ASSERT_GT(pid, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (rows_of(run) < 1 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_GE(rows_of(run), 1);
  const std::string holder = "is in use by another grasp train, pid " + std::to_string(pid) + " ";
  // (one epoch: were it not refused, it would end soon rather than train beside the holder for ever)
  for (const std::string& args : {"train --resume " + run.string() + " --quiet --set train.epochs=1",
                                  "train " + cfg.string() + " --quiet --set train.epochs=1 --out " + run.string()}) {
    SCOPED_TRACE(args);
    const CliRun second = grasp::testing::run_grasp(s, args);
    EXPECT_EQ(second.code, 3) << second.err;
    EXPECT_EQ(lines_in(second.err), 1) << second.err;  // nothing else: refused before any work
    EXPECT_NE(second.err.find(holder), std::string::npos) << second.err;
  }
  ::kill(pid, SIGKILL);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(slurp(run / ".lock"), std::to_string(pid) + "\n") << "the stale lock file of the killed run";

  const int64_t next = checkpoint_epoch(run / "checkpoints" / "last.safetensors");
  const CliRun resumed = grasp::testing::run_grasp(
      s, "train --resume " + run.string() + " --quiet --set train.epochs=" + std::to_string(next + 1));
  ASSERT_EQ(resumed.code, 0) << resumed.err;
  EXPECT_EQ(rows_of(run), next + 1);
}

// kill -9 at four global steps drawn from a seeded RNG (GRASP_FAULT_STEP=N:kill: right after step N
// is applied, before anything of it is saved), each time --resume (or a fresh start while no epoch
// had ended): the run ends with the losses of an uninterrupted one.
TEST(TrainCrash, KillNineAtRandomStepsThenResumeGivesTheLossesOfAnUninterruptedRun) {
  const Scratch s("train_kill_random");
  const int epochs = 4, steps = epochs * 3;
  const fs::path cfg = tiny_setup(s, epochs);
  const fs::path whole = s.dir / "whole", run = s.dir / "run";
  ASSERT_EQ(grasp::testing::run_grasp(s, "train " + cfg.string() + " --quiet --out " + whole.string()).code, 0);

  std::mt19937 rng(20240611);
  std::vector<int> kills(static_cast<size_t>(steps));
  std::iota(kills.begin(), kills.end(), 1);
  std::shuffle(kills.begin(), kills.end(), rng);
  kills.resize(4);
  std::sort(kills.begin(), kills.end());
  const auto last = run / "checkpoints" / "last.safetensors";
  auto train_args = [&] {
    return fs::exists(last) ? "train --resume " + run.string() + " --quiet"
                            : "train " + cfg.string() + " --quiet --out " + run.string();
  };
  for (int step : kills) {
    SCOPED_TRACE("killed after global step " + std::to_string(step));
    const CliRun killed = grasp::testing::run_command(
        s, "GRASP_FAULT_STEP=" + std::to_string(step) + ":kill " + GRASP_BINARY + " " + train_args());
    EXPECT_TRUE(killed.code == 137 || killed.code == -1) << killed.code << "\n" << killed.err;
    if (fs::exists(last)) {
      EXPECT_EQ(checkpoint_epoch(last), (step - 1) / 3) << "the epoch before the kill";
    }
  }
  const CliRun done = grasp::testing::run_grasp(s, train_args());
  ASSERT_EQ(done.code, 0) << done.err;
  EXPECT_EQ(rows_of(run), epochs);
  EXPECT_EQ(losses_of(run), losses_of(whole));
}
