// `mpirun -np 2 grasp train`: the trajectory of one process with the same global batch, resume with
// another rank count, a signal on one rank, a rank that dies, and errors, all on this machine.
#include <gtest/gtest.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/safetensors.h"
#include "support/cli_run.h"
#include "train/process_group.h"

extern char** environ;

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::Scratch;
using grasp::testing::slurp;

const std::string kMpirun = "mpirun --oversubscribe --allow-run-as-root --quiet -np ";

// How close two runs must be: losses (relative), weights and running statistics (absolute, relative
// above 1), the optimizer's state (< 0: not compared).
struct Tolerance {
  double loss, weights, buffers, optimizer;
};

// Everything within 1e-4 (measured with these settings: the losses equal to the 6 digits of
// metrics.csv, the weights within 2.9e-6, Adam's moments within 3.2e-7). The free-running
// trajectories are compared, and also single steps from the same state, which no drift can blur:
// with the reference's plain loss means instead of this weighted loss, this tiny network drifts
// apart at rounding level (its gradient switches with ReLU and max-pool: losses 1.4e-3 apart after
// 20 steps at lr 1e-3; in one process too, lr changed by 1e-3 relative moves Adam's first moments
// by 2.6 % in 7 steps), while single steps from the same state stay within 3e-8.
constexpr Tolerance kClose{1e-4, 1e-4, 1e-4, 1e-4};

// Skips where MPI is absent; fails where mpirun is installed but this grasp was built without MPI
// (scripts/setup.sh installs both, so CI cannot lose these tests silently).
#define REQUIRE_MPI()                                                                                       \
  if (!grasp::train::ProcessGroup::built_with_mpi()) {                                                      \
    if (std::system("command -v mpirun > /dev/null 2>&1") == 0) FAIL() << "mpirun is here, but grasp was built without MPI"; \
    GTEST_SKIP() << "no MPI here (scripts/setup.sh installs libopenmpi-dev and openmpi-bin)";               \
  }

// 10 synthetic scenes (8 train, 2 test) and a tiny GI-NNet with dropout, augmentation and the
// weighted loss of configs/ginnet_cornell75.yaml (its means divide by batch-dependent sums), one step
// of a global batch of 4 per epoch, so that metrics.csv holds the loss of every step.
fs::path tiny_config(const Scratch& s, const std::string& train_extra, int batch_size = 4, int output_size = 32) {
  const fs::path data = s.dir / "data", cfg = s.dir / "tiny.yaml";
  if (!fs::exists(data)) {
    EXPECT_EQ(grasp::testing::run_grasp(s, "synth --out " + data.string() + " --n 10 --seed 4").code, 0);
  }
  std::ofstream(cfg) << "model: {arch: ginnet, channel_size: 4, dropout: true, dropout_prob: 0.3}\n"
                        "data: {root: '" << data.string() << "', dataset: synthetic, output_size: " << output_size << ", split: 'seq:0.8', val_fraction: 0}\n"
                        "augment: {flip: true, rotate_deg: 20, translate_px: 3}\n"
                                                "loss: {grasp_pixel_weight: 5, angle_width_on_grasps: true}\n"
                        "train: {batch_size: " << batch_size << ", steps_per_epoch: 1, seed: 3, threads: 1" << train_extra << "}\n";
  return cfg;
}

CliRun train(const Scratch& s, int ranks, const std::string& args) {
  const std::string grasp = std::string(GRASP_BINARY) + " train " + args + " --quiet";
  return grasp::testing::run_command(s, ranks == 0 ? grasp : kMpirun + std::to_string(ranks) + " " + grasp);
}

// metrics.csv's column `name`, one value per epoch.
std::vector<double> column(const fs::path& run, const std::string& name) {
  std::ifstream in(run / "metrics.csv");
  std::string line;
  std::getline(in, line);
  std::vector<std::string> header;
  std::stringstream hs(line);
  for (std::string h; std::getline(hs, h, ',');) header.push_back(h);
  const auto at = std::find(header.begin(), header.end(), name);
  EXPECT_NE(at, header.end()) << name << " not in " << line;
  std::vector<double> values;
  while (std::getline(in, line)) {
    std::stringstream ls(line);
    std::string cell;
    for (long i = 0; i <= at - header.begin(); ++i) std::getline(ls, cell, ',');
    values.push_back(std::stod(cell));
  }
  return values;
}

enum class Part { weights, buffers, optimizer };

// The largest |a - b| / max(1, |a|) over one part of two checkpoints (the model's parameters, its
// batch-norm running statistics, or the optimizer's state), leaving out the biases of the
// convolutions that feed a training-mode batch norm (conv1..conv5 of GI-NNet), their optimizer
// state and those norms' running means: the biases' exact gradient is zero (the norm subtracts any
// constant), so Adam turns their rounding-noise gradients into lr-sized steps of random sign, in
// one process alone too (a 1e-8 relative change of the learning rate moves conv1.bias by 8e-4 in
// 20 steps), and the running means follow them. expect_zero_gradient_biases checks that premise.
double max_difference(const fs::path& a, const fs::path& b, Part part, std::string* where) {
  const auto fa = grasp::read_safetensors(a), fb = grasp::read_safetensors(b);
  EXPECT_EQ(fa.tensors.size(), fb.tensors.size());
  const std::regex zero_gradient(R"((optim\.)?conv[1-5]\.bias(\..*)?|bn[1-5]\.running_mean)");
  double worst = 0;
  for (const auto& [name, t] : fa.tensors) {
    const Part is = name.rfind("optim.", 0) == 0                ? Part::optimizer
                    : name.find(".running_") != std::string::npos ? Part::buffers
                                                                  : Part::weights;
    if (t.dtype != "F32" || is != part || std::regex_match(name, zero_gradient)) continue;
    EXPECT_TRUE(fb.contains(name)) << name;
    if (!fb.contains(name)) continue;
    const auto va = t.to_f32(), vb = fb.at(name).to_f32();
    for (size_t i = 0; i < va.size(); ++i) {
      const double d = std::fabs(va[i] - vb[i]) / std::max(1.0f, std::fabs(va[i]));
      if (d > worst) {
        worst = d;
        *where = name;
      }
    }
  }
  return worst;
}

// The losses of every step (relative) and the parts of the last checkpoints of two runs.
void expect_same_run(const fs::path& one, const fs::path& many, Tolerance tol, const std::string& what) {
  SCOPED_TRACE(what);
  const auto a = column(one, "loss"), b = column(many, "loss");
  ASSERT_EQ(a.size(), b.size());
  double worst_loss = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(b[i], a[i], tol.loss * std::fabs(a[i])) << "epoch (= step) " << i + 1;
    worst_loss = std::max(worst_loss, std::fabs(b[i] - a[i]) / std::fabs(a[i]));
  }
  const fs::path ca = one / "checkpoints/last.safetensors", cb = many / "checkpoints/last.safetensors";
  std::string w, bu, op;
  const double dw = max_difference(ca, cb, Part::weights, &w), db = max_difference(ca, cb, Part::buffers, &bu);
  const double dop = tol.optimizer >= 0 ? max_difference(ca, cb, Part::optimizer, &op) : -1;
  EXPECT_LT(dw, tol.weights) << w;
  EXPECT_LT(db, tol.buffers) << bu;
  if (tol.optimizer >= 0) {
    EXPECT_LT(dop, tol.optimizer) << op;
  }
  std::fprintf(stderr, "[ %s ] largest difference of the losses %.3g, weights %.3g (%s), running statistics %.3g (%s)",
               what.c_str(), worst_loss, dw, w.c_str(), db, bu.c_str());
  if (tol.optimizer >= 0) std::fprintf(stderr, ", optimizer state %.3g (%s)", dop, op.c_str());
  std::fprintf(stderr, "\n");
}

// Adam's first moment of each excluded bias after the first step (a tenth of its gradient) is at
// the rounding level: their gradients are zero, and leaving them out hides nothing.
void expect_zero_gradient_biases(const fs::path& first_step) {
  const auto f = grasp::read_safetensors(first_step);
  for (int k = 1; k <= 5; ++k) {
    const std::string name = "optim.conv" + std::to_string(k) + ".bias.exp_avg";
    ASSERT_TRUE(f.contains(name)) << name;
    for (float v : f.at(name).to_f32()) EXPECT_LT(std::fabs(v), 1e-6f) << name;
  }
}

// The pid of rank `rank` of the mpirun job training into `run` (from /proc), or -1.
pid_t rank_pid(const fs::path& run, int rank) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::string cmdline = slurp(e.path() / "cmdline"), env = slurp(e.path() / "environ");
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (cmdline.rfind(GRASP_BINARY, 0) != 0 || cmdline.find(run.string()) == std::string::npos) continue;
    std::replace(env.begin(), env.end(), '\0', '\n');
    if (("\n" + env).find("\nOMPI_COMM_WORLD_RANK=" + std::to_string(rank) + "\n") != std::string::npos)
      return static_cast<pid_t>(std::stol(name));
  }
  return -1;
}

pid_t spawn_shell(const std::string& command) {
  std::vector<std::string> argv = {"/bin/sh", "-c", "exec " + command};
  std::vector<char*> c_argv;
  for (auto& a : argv) c_argv.push_back(a.data());
  c_argv.push_back(nullptr);
  pid_t pid = -1;
  EXPECT_EQ(posix_spawn(&pid, "/bin/sh", nullptr, nullptr, c_argv.data(), environ), 0);
  return pid;
}

int rows(const fs::path& run) {
  const std::string text = slurp(run / "metrics.csv");
  return text.empty() ? 0 : static_cast<int>(std::count(text.begin(), text.end(), '\n')) - 1;
}

}  // namespace

TEST(TrainMpi, TwoRanksWithSynchronisedBatchNormFollowOneProcessOver20Steps) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_parity");
  const fs::path cfg = tiny_config(s, ", epochs: 20, sync_batchnorm: true");
  const CliRun first = train(s, 0, cfg.string() + " --set train.epochs=1 --out " + (s.dir / "first").string());
  ASSERT_EQ(first.code, 0) << first.err;
  expect_zero_gradient_biases(s.dir / "first" / "checkpoints/last.safetensors");
  const CliRun one = train(s, 0, cfg.string() + " --out " + (s.dir / "one").string());
  ASSERT_EQ(one.code, 0) << one.err;
  const CliRun two = train(s, 2, cfg.string() + " --out " + (s.dir / "two").string());
  ASSERT_EQ(two.code, 0) << two.out << two.err;
  ASSERT_EQ(column(s.dir / "two", "loss").size(), 20u);
  // Dropout (p 0.3) and augmentation are on: the masks and transforms follow the global sample index.
  expect_same_run(s.dir / "one", s.dir / "two", kClose, "20 steps, 1 process and 2 ranks");

  // One step at a time from the same state (the one-process run's after steps 0, 9 and 19, resumed by
  // two ranks): the step of 2 ranks is the step of 1 process, optimizer state included.
  const fs::path ref = s.dir / "ref";
  for (const int k : {1, 10, 20}) {
    SCOPED_TRACE("step " + std::to_string(k));
    if (k > 1) {  // the one-process run, up to step k - 1
      ASSERT_EQ(train(s, 0, (k == 10 ? cfg.string() + " --out " : std::string("--resume ")) + ref.string() +
                                " --set train.epochs=" + std::to_string(k - 1)).code, 0);
    }
    const fs::path fork = s.dir / ("fork" + std::to_string(k));
    const CliRun stepped = k == 1 ? train(s, 2, cfg.string() + " --set train.epochs=1 --out " + fork.string())
                                  : (fs::copy(ref, fork, fs::copy_options::recursive),
                                     train(s, 2, "--resume " + fork.string() + " --set train.epochs=" + std::to_string(k)));
    ASSERT_EQ(stepped.code, 0) << stepped.err;
    const fs::path after = k == 1 ? s.dir / "first" : ref;
    if (k > 1) {  // and its step k
      ASSERT_EQ(train(s, 0, "--resume " + ref.string() + " --set train.epochs=" + std::to_string(k)).code, 0);
    }
    expect_same_run(after, fork, kClose, "step " + std::to_string(k) + " from the same state");
  }
  const std::string log = slurp(s.dir / "two" / "train.log");
  EXPECT_NE(log.find("data-parallel: 2 ranks, each a shard of every batch of 4, synchronised batch norm"), std::string::npos) << log;
  EXPECT_EQ(log.find("run "), log.rfind("run ")) << "rank 0 alone writes train.log:\n" << log;
  for (double sec : column(s.dir / "two", "allreduce_s")) EXPECT_GE(sec, 0.0);
  EXPECT_NE(two.out.find("run: " + (s.dir / "two").string()), std::string::npos) << "rank 0 reports\n" << two.out;
  EXPECT_EQ(two.out.find("run: "), two.out.rfind("run: ")) << "only rank 0 reports\n" << two.out;

  // Per-rank batch norm (the default, as PyTorch DDP): each rank normalises its own shard.
  const fs::path per_rank_cfg = tiny_config(s, ", epochs: 20");
  const CliRun per_rank = train(s, 2, per_rank_cfg.string() + " --out " + (s.dir / "per_rank").string());
  ASSERT_EQ(per_rank.code, 0) << per_rank.err;
  const auto a = column(s.dir / "one", "loss"), b = column(s.dir / "per_rank", "loss");
  EXPECT_GT(std::fabs(b.back() - a.back()), 1e-4 * std::fabs(a.back())) << "shard statistics differ from the batch's";
}

// Rank 1 dies (SIGKILL) after step 5; mpirun ends rank 0; the last checkpoint is whole,
// and one process resumes it to the trajectory of a run that was never stopped; then three ranks
// continue that run, again on the same trajectory.
TEST(TrainMpi, ARankThatDiesLeavesTheLastCheckpointAndTheRunResumesWithOtherRankCounts) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_resume");
  const fs::path cfg = tiny_config(s, ", epochs: 8, sync_batchnorm: true");
  ASSERT_EQ(train(s, 0, cfg.string() + " --out " + (s.dir / "one").string()).code, 0);
  const fs::path run = s.dir / "run";
  const CliRun died = grasp::testing::run_command(
      s, "GRASP_FAULT_STEP=5:kill GRASP_FAULT_RANK=1 " + kMpirun + "2 " + GRASP_BINARY + " train " + cfg.string() +
             " --quiet --set train.epochs=8 --out " + run.string());
  EXPECT_NE(died.code, 0);
  // mpirun SIGTERMs rank 0, blocked in a collective with the dead rank: its one line names the checkpoint.
  EXPECT_NE(died.err.find("grasp: rank 0 of 2: SIGTERM: stopping at the next step (if a rank has died, the launcher "
                          "ends this one: the last checkpoint, " + (run / "checkpoints" / "last.safetensors").string() +
                          ", is whole"),
            std::string::npos)
      << died.err;
  // Epochs 1-4 were saved; rank 0 may have saved epoch 5 too (it needs rank 1 again only at step 6).
  EXPECT_TRUE(rows(run) == 4 || rows(run) == 5) << rows(run);
  const CliRun resumed_alone = train(s, 0, "--resume " + run.string() + " --set train.epochs=6");
  ASSERT_EQ(resumed_alone.code, 0) << resumed_alone.err;
  EXPECT_NE(slurp(run / "train.log").find("resumed from"), std::string::npos);
  const CliRun resumed_by_three = train(s, 3, "--resume " + run.string() + " --set train.epochs=8");
  ASSERT_EQ(resumed_by_three.code, 0) << resumed_by_three.out << resumed_by_three.err;
  expect_same_run(s.dir / "one", run, kClose, "8 steps, 2 ranks, then 1, then 3");
}

TEST(TrainMpi, ASignalToOneRankStopsEveryRankWithTheStateSaved) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_signal");
  const fs::path cfg = tiny_config(s, ", epochs: 100000");
  const fs::path run = s.dir / "run";
  const pid_t mpirun = spawn_shell(kMpirun + "2 " + GRASP_BINARY + " train " + cfg.string() + " --quiet --out " +
                                   run.string() + " > " + (s.dir / "out.txt").string() + " 2> " +
                                   (s.dir / "err.txt").string());
  ASSERT_GT(mpirun, 0);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (rows(run) < 2 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const pid_t rank1 = rank_pid(run, 1);
  ASSERT_GT(rank1, 0) << "rank 1 of the job not found in /proc";
  ::kill(rank1, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(mpirun, &status, 0), mpirun);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 130) << slurp(s.dir / "err.txt");
  EXPECT_NE(slurp(s.dir / "err.txt").find("train: interrupted; state saved"), std::string::npos) << slurp(s.dir / "err.txt");
  EXPECT_NE(slurp(run / "train.log").find("interrupted at epoch"), std::string::npos);
  const CliRun resumed = train(s, 0, "--resume " + run.string() + " --set train.epochs=" + std::to_string(rows(run) + 1));
  EXPECT_EQ(resumed.code, 0) << resumed.err;
}

TEST(TrainMpi, AnErrorEveryRankMeetsIsOneLineAndTooSmallBatchesAreRefused) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_error");
  const fs::path cfg = tiny_config(s, ", epochs: 2", 3);  // 8 images: batches of 3, 3 and 2
  const CliRun r = train(s, 3, cfg.string() + " --out " + (s.dir / "run").string());
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find("train: 3 ranks need at least 3 images in every batch, but 8 training images in batches of 3 "
                       "leave 2 in the last one"),
            std::string::npos)
      << r.err;
  size_t lines = 0;
  for (size_t at = r.err.find("grasp: error:"); at != std::string::npos; at = r.err.find("grasp: error:", at + 1)) ++lines;
  EXPECT_EQ(lines, 1u) << r.err;
}

// Step k of two ranks from the one-process run's state after step k - 1 (k = 1: from the start) equals
// the one-process run's step k: the data-parallel step itself, which no drift of a free-running pair of
// runs can blur (a semi-supervised loss thresholds the teacher's maps: a rounding-level change of a
// weight flips pixels across the threshold and the trajectories part at 1e-4 within a few steps).
void expect_same_steps(const Scratch& s, const std::string& args, const std::string& tag, std::initializer_list<int> steps) {
  const fs::path ref = s.dir / (tag + "_ref");
  int done = 0;
  for (const int k : steps) {
    SCOPED_TRACE(tag + " step " + std::to_string(k));
    if (k - 1 > done) {  // the one-process run, up to step k - 1
      ASSERT_EQ(train(s, 0, (done == 0 ? args + " --out " : std::string("--resume ")) + ref.string() +
                                " --set train.epochs=" + std::to_string(k - 1)).code, 0);
      done = k - 1;
    }
    const fs::path fork = s.dir / (tag + "_fork" + std::to_string(k)), first = s.dir / (tag + "_first");
    const CliRun stepped = k == 1 ? train(s, 2, args + " --set train.epochs=1 --out " + fork.string())
                                  : (fs::copy(ref, fork, fs::copy_options::recursive),
                                     train(s, 2, "--resume " + fork.string() + " --set train.epochs=" + std::to_string(k)));
    ASSERT_EQ(stepped.code, 0) << stepped.out << stepped.err;
    if (k == 1) {
      ASSERT_EQ(train(s, 0, args + " --set train.epochs=1 --out " + first.string()).code, 0);
    } else {
      ASSERT_EQ(train(s, 0, "--resume " + ref.string() + " --set train.epochs=" + std::to_string(k)).code, 0);
      done = k;
    }
    expect_same_run(k == 1 ? first : ref, fork, kClose, tag + ": step " + std::to_string(k) + " from the same state");
  }
}

// The mean teacher across ranks: each rank's shard of the labelled batch and of the step's unlabelled
// crops, the teacher updated on every rank from the same student (never sent): a step of two ranks
// with synchronised batch norm is the step of one process, the teacher's weights included (checkpoint
// tensors optim.hook.mean_teacher.*, compared with the optimizer's state); fewer crops than ranks
// are refused.
TEST(TrainMpi, MeanTeacherStepOfTwoRanksIsTheStepOfOneProcess) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_mean_teacher");
  const fs::path cfg = tiny_config(s, ", epochs: 12, sync_batchnorm: true, objective: mean_teacher}\n"
                                      "semi: {unlabelled_batch: 4, rampup_steps: 3, confidence: 0.05");
  const std::string args = cfg.string() + " --set data.labels=train:0.5:1";
  expect_same_steps(s, args, "mt", {1, 6, 12});
  const auto cons = column(s.dir / "mt_ref", "loss_cons");
  ASSERT_EQ(cons.size(), 12u);
  EXPECT_GT(cons.back(), 0.0) << "no consistency term: the test compares nothing of the teacher";
  EXPECT_TRUE(grasp::read_safetensors(s.dir / "mt_ref/checkpoints/last.safetensors").contains("optim.hook.mean_teacher.conv1.weight"))
      << "the teacher is not in the checkpoint";

  const CliRun few = train(s, 3, args + " --set semi.unlabelled_batch=2 --out " + (s.dir / "few").string());
  EXPECT_EQ(few.code, 2) << few.err;
  EXPECT_NE(few.err.find("key 'semi.unlabelled_batch': expected at least one unlabelled crop per data-parallel rank (3 ranks), got 2"),
            std::string::npos)
      << few.err;
}

// Self-training across ranks: every rank pseudo-labels the same images with the same teacher, the
// batches of labelled and pseudo-labelled images are sharded with their image weights in the global
// denominators: a step of two ranks is the step of one process.
TEST(TrainMpi, SelfTrainingStepOfTwoRanksIsTheStepOfOneProcess) {
  REQUIRE_MPI();
  const Scratch s("train_mpi_self_training");
  const fs::path cfg = tiny_config(s, ", epochs: 12, sync_batchnorm: true");
  const std::string labels = " --set data.labels=train:0.5:1";
  ASSERT_EQ(train(s, 0, cfg.string() + labels + " --out " + (s.dir / "teacher").string()).code, 0);
  const std::string args = cfg.string() + labels +
                           " --set train.objective=self_training --set semi.confidence=0.05 --set semi.pseudo_min_distance=4"
                           " --set semi.teacher_checkpoint=" +
                           (s.dir / "teacher/checkpoints/best.safetensors").string();
  expect_same_steps(s, args, "st", {1, 6, 12});
  const std::string log = slurp(s.dir / "st_fork12" / "train.log");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex(R"(self-training: ([0-9]+) of ([0-9]+) unlabelled images pseudo-labelled)"))) << log;
  EXPECT_GT(std::stoi(m[1]), 0) << "no pseudo-label: the test compares supervised runs";
}
