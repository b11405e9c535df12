// Training runs: run directory contents, and exact resume after an interruption at any step.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <thread>
#include <vector>

#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;

static TrainConfig tiny_config(const std::filesystem::path& root, int epochs) {
  TrainConfig c = parse_config(
      "model: {arch: ginnet, channel_size: 4}\n"
      "data: {split: 'fold:1/75', val_fraction: 0.03}\n"
      "train: {batch_size: 2, steps_per_epoch: 2, seed: 11}\n",
      "tiny.yaml", {"data.root=" + root.string(), "train.epochs=" + std::to_string(epochs)});
  return c;
}

using grasp::testing::losses_of;
using grasp::testing::metrics_rows;
using grasp::testing::slurp;

TEST(Training, ResumeAfterInterruptionGivesTheSameLosses) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("resume");
  const auto& base = tmp.dir;
  RunOptions full;
  full.run_dir = base / "full";
  const RunSummary a = run_training(tiny_config(root, 2), full);
  EXPECT_EQ(a.epochs_done, 2);
  for (const char* f : {"config.yaml", "split.txt", "val_ids.txt", "metrics.csv", "train.log", "curves.png",
                        "checkpoints/last.safetensors", "checkpoints/best.safetensors", "test_eval.md", "test_sheet.jpg"})
    EXPECT_TRUE(std::filesystem::exists(full.run_dir / f)) << f;
  {
    // Model selection: the best epoch has the highest validation accuracy and, among those, the
    // lowest validation loss (logged as val_loss in metrics.csv).
    const std::string csv = slurp(full.run_dir / "metrics.csv");  // its header comes first
    ASSERT_EQ(csv.substr(0, csv.find(",val_images")), "epoch,step,lr,loss,loss_pos,loss_cos,loss_sin,loss_width,val_accuracy,val_loss");
    int best_epoch = -1, e = 0;
    double best_acc = -1, best_loss = 1e300;
    for (const auto& f : metrics_rows(full.run_dir)) {
      ASSERT_GE(f.size(), 10u);
      const double acc = std::stod(f[8]), loss = std::stod(f[9]);
      EXPECT_TRUE(loss > 0 && std::isfinite(loss)) << f[9];
      if (acc > best_acc || (acc == best_acc && loss < best_loss)) best_acc = acc, best_loss = loss, best_epoch = e;
      ++e;
    }
    EXPECT_EQ(a.best_epoch, best_epoch);
  }

  // 1) stop at an epoch boundary (epochs=1), then resume to 2 epochs
  RunOptions part;
  part.run_dir = base / "part";
  run_training(tiny_config(root, 1), part);
  part.resume = true;
  run_training(tiny_config(root, 2), part);
  EXPECT_EQ(losses_of(part.run_dir), losses_of(full.run_dir));

  // 2) stop inside the first epoch (after one step: the flag is raised before the second step)
  RunOptions mid;
  mid.run_dir = base / "mid";
  std::atomic<bool> stop{false};
  mid.stop = &stop;
  std::thread raiser([&] {
    while (!std::filesystem::exists(mid.run_dir / "config.yaml")) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    stop = true;
  });
  const RunSummary s = run_training(tiny_config(root, 2), mid);
  raiser.join();
  EXPECT_TRUE(s.interrupted);
  stop = false;
  mid.resume = true;
  const RunSummary done = run_training(tiny_config(root, 2), mid);
  EXPECT_FALSE(done.interrupted);
  EXPECT_EQ(losses_of(mid.run_dir), losses_of(full.run_dir));
}

// Interrupted after batch 2 of 3 in the second epoch (a known index inside an epoch): the summary
// and train.log name that batch, the resumed run replays the epoch's first two batches (its next
// step is batch 3 of epoch 2) and ends with the losses of the uninterrupted run.
TEST(Training, ResumeInsideAnEpochReplaysItsBatchesExactly) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("resume_mid_epoch");
  const TrainConfig c = parse_config(to_yaml(tiny_config(root, 2)), "tiny.yaml", {"train.steps_per_epoch=3"});
  RunOptions full;
  full.run_dir = tmp.dir / "full";
  run_training(c, full);

  RunOptions mid;
  mid.run_dir = tmp.dir / "mid";
  std::atomic<bool> stop{false};
  mid.stop = &stop;
  std::vector<std::pair<int, int>> steps;
  mid.after_step = [&](int epoch, int done) {
    steps.emplace_back(epoch, done);
    if (epoch == 1 && done == 2) stop = true;
  };
  const RunSummary s = run_training(c, mid);
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(s.epochs_done, 1);
  EXPECT_EQ(s.stopped_at_batch, 2);
  EXPECT_EQ(steps, (std::vector<std::pair<int, int>>{{0, 1}, {0, 2}, {0, 3}, {1, 1}, {1, 2}}));
  EXPECT_NE(slurp(mid.run_dir / "train.log").find("interrupted at epoch 2 batch 2"), std::string::npos);
  EXPECT_EQ(metrics_rows(mid.run_dir).size(), 1u);

  steps.clear();
  stop = false;
  mid.resume = true;
  const RunSummary done = run_training(c, mid);
  EXPECT_FALSE(done.interrupted);
  EXPECT_EQ(steps, (std::vector<std::pair<int, int>>{{1, 3}}));
  EXPECT_NE(slurp(mid.run_dir / "train.log").find("at epoch 2, batch 2, step 5"), std::string::npos);
  EXPECT_EQ(losses_of(mid.run_dir), losses_of(full.run_dir));
}

// The best epoch by validation loss alone, with the loss and target options of the Cornell-75
// recipe switched on (they must train end to end: finite losses, a best checkpoint).
TEST(Training, SelectOnValidationLossWithTheGraspLossOptions) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("select");
  const auto& base = tmp.dir;
  TrainConfig c = tiny_config(root, 3);
  c = parse_config(to_yaml(c), "tiny.yaml",
                   {"train.select_metric=loss", "loss.grasp_pixel_weight=5", "loss.angle_width_on_grasps=true",
                    "data.target_quality=gaussian", "data.target_width_scale=150"});
  RunOptions o;
  o.run_dir = base;
  const RunSummary s = run_training(c, o);
  EXPECT_EQ(s.epochs_done, 3);
  int best_epoch = -1, e = 0;
  double best_loss = 1e300;
  for (const auto& f : metrics_rows(base)) {
    ASSERT_GE(f.size(), 10u);
    const double train_loss = std::stod(f[3]), val_loss = std::stod(f[9]);
    EXPECT_TRUE(std::isfinite(train_loss) && train_loss > 0) << f[3];
    if (val_loss < best_loss) best_loss = val_loss, best_epoch = e;
    ++e;
  }
  EXPECT_EQ(s.best_epoch, best_epoch);
  EXPECT_NE(slurp(base / "config.yaml").find("select_metric: loss"), std::string::npos);
  EXPECT_TRUE(std::filesystem::exists(base / "checkpoints/best.safetensors"));
}
