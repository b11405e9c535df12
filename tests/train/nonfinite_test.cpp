// train.on_nonfinite: a NaN loss or gradient (injected with GRASP_FAULT_STEP) stops the run with one
// line and an intact last checkpoint, or (skip) leaves the step out, counts it, and stops after
// train.max_nonfinite_in_a_row in a row. Each test fails if the trainer ignored its option.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <sstream>

#include "common/check.h"
#include "common/fault.h"
#include "common/safetensors.h"
#include "nn/checkpoint.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"
#include "train/trainer.h"
#include "support/tiny_config.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::losses_of;
using grasp::testing::metrics_rows;
using grasp::testing::Scratch;
using grasp::testing::slurp;
namespace fs = std::filesystem;

namespace {

using grasp::testing::tiny_config;

RunSummary train_in(const fs::path& dir, const TrainConfig& c, bool resume = false) {
  RunOptions o;
  o.run_dir = dir;
  o.resume = resume;
  return run_training(c, o);
}

// GRASP_FAULT_STEP=spec while it lives.
struct StepFaultEnv {
  explicit StepFaultEnv(const std::string& spec) { ::setenv("GRASP_FAULT_STEP", spec.c_str(), 1); }
  ~StepFaultEnv() { ::unsetenv("GRASP_FAULT_STEP"); }
};

// The message of the RuntimeFailure that `run` throws ("" and a test failure when it throws none).
template <typename F>
std::string runtime_failure_of(F run) {
  try {
    run();
  } catch (const RuntimeFailure& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "expected a grasp::RuntimeFailure (exit code 3), got: " << e.what();
    return "";
  }
  ADD_FAILURE() << "expected the run to stop with a grasp::RuntimeFailure";
  return "";
}

// The metrics.csv column `name` of every row; a test failure when there is no such column.
std::vector<std::string> column(const fs::path& run, const std::string& name) {
  const std::string csv = slurp(run / "metrics.csv");
  std::stringstream header(csv.substr(0, csv.find('\n')));
  size_t col = 0, at = 0;
  bool found = false;
  for (std::string cell; std::getline(header, cell, ','); ++at)
    if (cell == name) col = at, found = true;
  EXPECT_TRUE(found) << name << " is not a column of " << csv.substr(0, csv.find('\n'));
  std::vector<std::string> out;
  for (const auto& row : metrics_rows(run)) out.push_back(found && col < row.size() ? row[col] : "");
  return out;
}

// The ids "images [a, b]" in a message names.
std::vector<std::string> images_named(const std::string& msg) {
  const size_t at = msg.find("images [");
  if (at == std::string::npos) return {};
  std::stringstream list(msg.substr(at + 8, msg.find(']', at) - at - 8));
  std::vector<std::string> ids;
  for (std::string id; std::getline(list, id, ',');) ids.push_back(id.substr(id.find_first_not_of(' ')));
  return ids;
}

std::set<std::string> train_ids(const fs::path& run) {
  std::stringstream in(slurp(run / "split.txt"));
  std::set<std::string> ids;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("train ", 0) == 0) ids.insert(line.substr(6));
  return ids;
}

bool all_finite(const SafeTensorsFile& f) {
  for (const auto& [name, t] : f.tensors)
    if (t.dtype == "F32")
      for (float v : t.to_f32())
        if (!std::isfinite(v)) return false;
  return true;
}

}  // namespace

// stop: a NaN loss at the first step of epoch 2 ends the run with one line naming the epoch, the
// step, the batch's images and the last good checkpoint, which is epoch 1's, whole, and resumes to
// the losses of an uninterrupted run.
TEST(Nonfinite, StopNamesTheStepItsImagesAndTheLastCheckpointWhichStaysIntact) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const Scratch tmp("nonfinite_stop");
  const TrainConfig c = tiny_config(root, {});
  train_in(tmp.dir / "whole", c);
  const fs::path run = tmp.dir / "stopped";
  std::string msg;
  {
    const StepFaultEnv nan("3:nan");
    msg = runtime_failure_of([&] { train_in(run, c); });
  }
  const fs::path last = run / "checkpoints" / "last.safetensors";
  EXPECT_EQ(msg.find('\n'), std::string::npos) << "one line: " << msg;
  EXPECT_NE(msg.find("non-finite loss (nan) at epoch 2, batch 1 (global step 3)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the last good checkpoint is " + last.string()), std::string::npos) << msg;
  const std::vector<std::string> ids = images_named(msg);
  EXPECT_EQ(ids.size(), 2u) << msg;
  const std::set<std::string> train = train_ids(run);
  for (const auto& id : ids) EXPECT_TRUE(train.count(id)) << id << " is not a training image";
  EXPECT_NE(slurp(run / "train.log").find(msg), std::string::npos) << "train.log has the line too";

  // The last checkpoint is epoch 1's, whole and finite, and continues exactly.
  nn::CheckpointMeta meta;
  nn::load_model(last, {}, &meta);  // strict: every tensor read back
  EXPECT_EQ(meta.epoch, 1);
  EXPECT_EQ(meta.step, 2);
  EXPECT_TRUE(all_finite(read_safetensors(last)));
  EXPECT_EQ(metrics_rows(run).size(), 1u);
  train_in(run, c, /*resume=*/true);
  EXPECT_EQ(losses_of(run), losses_of(tmp.dir / "whole"));
}

// A gradient check means: after backward, any non-finite value in any parameter gradient (here the
// loss stays finite). Without the check the NaN would be applied and the loss of step 3 would be NaN.
TEST(Nonfinite, StopAtANonFiniteGradientWithAFiniteLoss) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const Scratch tmp("nonfinite_grad");
  const StepFaultEnv nan("2:nan_grad");
  const std::string msg = runtime_failure_of([&] { train_in(tmp.dir, tiny_config(root, {})); });
  EXPECT_NE(msg.find("non-finite gradient of "), std::string::npos) << msg;
  EXPECT_NE(msg.find("at epoch 1, batch 2 (global step 2)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the last good checkpoint is none"), std::string::npos) << msg;
  EXPECT_FALSE(fs::exists(tmp.dir / "checkpoints" / "last.safetensors"));
}

// skip: the NaN step 3 of a 3-step epoch is not applied, so the epoch ends with the weights, the
// Adam state (moments, step count) and the mean loss of a 2-step epoch; metrics.csv counts it.
TEST(Nonfinite, SkipLeavesTheStepOutAndCountsIt) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const Scratch tmp("nonfinite_skip");
  for (const char* fault : {"3:nan", "3:nan_grad"}) {
    SCOPED_TRACE(fault);
    const fs::path run = tmp.dir / (std::string(fault).find("grad") == std::string::npos ? "skip_loss" : "skip_grad");
    {
      const StepFaultEnv nan(fault);
      train_in(run, tiny_config(root, {"train.epochs=1", "train.steps_per_epoch=3", "train.on_nonfinite=skip"}));
    }
    const fs::path two = tmp.dir / "two_steps";
    if (!fs::exists(two)) train_in(two, tiny_config(root, {"train.epochs=1", "train.steps_per_epoch=2"}));

    const SafeTensorsFile a = read_safetensors(run / "checkpoints" / "last.safetensors");
    const SafeTensorsFile b = read_safetensors(two / "checkpoints" / "last.safetensors");
    ASSERT_EQ(a.tensors.size(), b.tensors.size());
    int optim = 0;
    for (const auto& [name, t] : b.tensors) {
      ASSERT_TRUE(a.contains(name)) << name;
      EXPECT_TRUE(a.at(name).bytes == t.bytes) << name << " differs from the 2-step run's";
      optim += name.rfind("optim.", 0) == 0;
    }
    EXPECT_GT(optim, 0) << "the optimizer state is compared too";
    EXPECT_EQ(nn::read_checkpoint_meta(a)->step, 2);
    EXPECT_EQ(column(run, "nonfinite_skipped"), (std::vector<std::string>{"1"}));
    EXPECT_EQ(column(run, "loss"), column(two, "loss"));
    EXPECT_NE(slurp(run / "train.log").find("skipped epoch 1 batch 3 (global step 3): non-finite"), std::string::npos);
  }
}

// skip with max_nonfinite_in_a_row 2: steps 2, 4 and 5 are NaN. Step 3 ends the first streak, so
// the run goes on until step 5 (the second in a row) and stops there as `stop` does.
TEST(Nonfinite, SkipStopsAfterMaxInARow) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const Scratch tmp("nonfinite_in_a_row");
  const StepFaultEnv nan("2,4-5:nan");
  const TrainConfig c =
      tiny_config(root, {"train.steps_per_epoch=3", "train.on_nonfinite=skip", "train.max_nonfinite_in_a_row=2"});
  const std::string msg = runtime_failure_of([&] { train_in(tmp.dir, c); });
  EXPECT_NE(msg.find("2 non-finite steps in a row (train.max_nonfinite_in_a_row 2)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("at epoch 2, batch 2 (global step 5)"), std::string::npos) << msg;
  EXPECT_NE(msg.find("the last good checkpoint is " + (tmp.dir / "checkpoints" / "last.safetensors").string()),
            std::string::npos)
      << msg;
  EXPECT_EQ(column(tmp.dir, "nonfinite_skipped"), (std::vector<std::string>{"1"}));
  nn::CheckpointMeta meta;
  nn::load_model(tmp.dir / "checkpoints" / "last.safetensors", {}, &meta);
  EXPECT_EQ(meta.epoch, 1);
  EXPECT_EQ(meta.step, 2);
}

TEST(Nonfinite, ConfigKeysAreValidatedAndResolved) {
  const std::string base = "data: {root: /x}\n";
  const TrainConfig d = parse_config(base, "t.yaml");
  EXPECT_EQ(d.train.on_nonfinite, "stop");
  EXPECT_EQ(d.train.max_nonfinite_in_a_row, 5);
  const TrainConfig s = parse_config(base, "t.yaml", {"train.on_nonfinite=skip", "train.max_nonfinite_in_a_row=3"});
  const TrainConfig back = parse_config(to_yaml(s), "resolved.yaml");
  EXPECT_EQ(back.train.on_nonfinite, "skip");
  EXPECT_EQ(back.train.max_nonfinite_in_a_row, 3);
  try {
    parse_config(base, "t.yaml", {"train.on_nonfinite=ignore"});
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("t.yaml: key 'train.on_nonfinite': expected stop"), std::string::npos) << e.what();
  }
  try {
    parse_config(base, "t.yaml", {"train.max_nonfinite_in_a_row=0"});
    ADD_FAILURE() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("key 'train.max_nonfinite_in_a_row': expected at least 1"), std::string::npos)
        << e.what();
  }
}

TEST(Nonfinite, AMalformedStepFaultIsAnErrorNamingIt) {
  for (const char* bad : {"3", "0:nan", "3:nans", "5-2:kill", "x:nan"}) {
    const StepFaultEnv env(bad);
    EXPECT_THROW(nonfinite_fault_at(1), Error) << bad;
  }
  const StepFaultEnv env("2,4-6:nan_grad");
  EXPECT_EQ(nonfinite_fault_at(1), StepFault::none);
  EXPECT_EQ(nonfinite_fault_at(2), StepFault::nan_gradient);
  EXPECT_EQ(nonfinite_fault_at(5), StepFault::nan_gradient);
  EXPECT_EQ(nonfinite_fault_at(7), StepFault::none);
}
