// Hooks around the loop: called after every step and epoch, and their state resumes exactly with the run.
#include <gtest/gtest.h>

#include <atomic>
#include <filesystem>

#include "common/check.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"
#include "train/hooks.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;

namespace {

TrainConfig tiny(const std::filesystem::path& root) {
  return parse_config(
      "model: {arch: ginnet, channel_size: 4}\n"
      "data: {split: 'fold:1/75', val_fraction: 0.03}\n"
      "train: {epochs: 2, batch_size: 2, steps_per_epoch: 3, seed: 11}\n",
      "tiny.yaml", {"data.root=" + root.string()});
}

// Counts steps and sums their global numbers: state that a resume must carry over.
class Counter : public TrainHook {
 public:
  std::string name() const override { return "counter"; }
  void after_step(const StepInfo& i) override {
    ++steps;
    sum += i.step;
    seen.emplace_back(i.epoch, i.batches_done);
  }
  void after_epoch(int epoch) override { epochs.push_back(epoch); }
  nlohmann::json state() const override { return {{"steps", steps}, {"sum", sum}}; }
  void load_state(const nlohmann::json& j) override {
    steps = j.at("steps");
    sum = j.at("sum");
    loaded = true;
  }
  int steps = 0;
  long sum = 0;
  bool loaded = false;
  std::vector<int> epochs;
  std::vector<std::pair<int, int>> seen;
};

}  // namespace

TEST(TrainHooks, CalledAfterEveryStepAndEpochAndTheirStateResumesExactly) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("hooks");
  const TrainConfig c = tiny(root);

  auto whole = std::make_shared<Counter>();
  RunOptions full;
  full.run_dir = tmp.dir / "full";
  full.hooks = {whole};
  run_training(c, full);
  EXPECT_EQ(whole->steps, 6);
  EXPECT_EQ(whole->sum, 1 + 2 + 3 + 4 + 5 + 6);
  EXPECT_EQ(whole->epochs, (std::vector<int>{0, 1}));
  EXPECT_EQ(whole->seen, (std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {0, 3}, {1, 1}, {1, 2}, {1, 3}}));
  EXPECT_FALSE(whole->loaded);

  // Stopped after batch 2 of epoch 2; a fresh hook on --resume starts from the saved state.
  auto first = std::make_shared<Counter>(), second = std::make_shared<Counter>();
  std::atomic<bool> stop{false};
  RunOptions mid;
  mid.run_dir = tmp.dir / "mid";
  mid.stop = &stop;
  mid.hooks = {first, after_step_hook("stopper", [&](const StepInfo& i) { stop = i.epoch == 1 && i.batches_done == 2; })};
  ASSERT_TRUE(run_training(c, mid).interrupted);
  EXPECT_EQ(first->steps, 5);
  EXPECT_EQ(first->epochs, (std::vector<int>{0}));
  stop = false;
  mid.resume = true;
  mid.hooks = {second, after_step_hook("stopper", [](const StepInfo&) {})};
  run_training(c, mid);
  EXPECT_TRUE(second->loaded);
  EXPECT_EQ(second->steps, whole->steps);
  EXPECT_EQ(second->sum, whole->sum);
  EXPECT_EQ(second->seen, (std::vector<std::pair<int, int>>{{1, 3}}));
  EXPECT_EQ(second->epochs, (std::vector<int>{1}));
  EXPECT_EQ(grasp::testing::losses_of(mid.run_dir), grasp::testing::losses_of(full.run_dir));
}

TEST(TrainHooks, TwoHooksOfOneNameAreRefused) {
  HookList hooks;
  hooks.add(after_step_hook("same", [](const StepInfo&) {}));
  EXPECT_THROW(hooks.add(after_step_hook("same", [](const StepInfo&) {})), Error);
  EXPECT_THROW(hooks.add(nullptr), Error);
  EXPECT_EQ(hooks.size(), 1u);
  EXPECT_TRUE(hooks.state().empty()) << "a hook without state saves nothing";
}
