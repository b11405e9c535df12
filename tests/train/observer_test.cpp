// The training entry point's observer: status lines, a step report per step, an epoch report per
// epoch equal to metrics.csv's row, a stop after an epoch that --resume continues exactly, and the
// thread count put back after a run.
#include <gtest/gtest.h>

#include <omp.h>

#include <algorithm>
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "support/run_dir.h"
#include "support/scratch.h"
#include "support/shared.h"
#include "support/tiny_config.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;

namespace {

// Records what it is told; stops after epoch `stop_after` (0-based) when >= 0.
struct Recorder : RunObserver {
  int stop_after = -1;
  std::vector<std::string> messages;
  std::vector<StepProgress> steps;
  std::vector<EpochReport> epochs;
  void message(const std::string& line) override { messages.push_back(line); }
  void step(const StepProgress& p) override { steps.push_back(p); }
  bool epoch(const EpochReport& r) override {
    epochs.push_back(r);
    return r.epoch != stop_after;
  }
};

double column(const EpochReport& r, const std::string& name) {
  for (const auto& [k, v] : r.row)
    if (k == name) return v;
  ADD_FAILURE() << "no column " << name;
  return 0;
}

}  // namespace

TEST(RunObserver, IsToldEveryStepAndEveryEpochWithTheMetricsCsvRow) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("observer");
  Recorder rec;
  RunOptions o;
  o.run_dir = tmp.dir / "run";
  o.observer = &rec;
  const RunSummary s = run_training(grasp::testing::tiny_config(root, {"train.epochs=3"}), o);
  EXPECT_EQ(s.epochs_done, 3);
  ASSERT_EQ(rec.steps.size(), 6u);  // 3 epochs of 2 steps
  for (size_t i = 0; i < rec.steps.size(); ++i) {
    EXPECT_EQ(rec.steps[i].epoch, static_cast<int>(i / 2));
    EXPECT_EQ(rec.steps[i].epochs, 3);
    EXPECT_EQ(rec.steps[i].batch, static_cast<int>(i % 2) + 1);
    EXPECT_EQ(rec.steps[i].batches, 2);
    EXPECT_GT(rec.steps[i].loss, 0);
  }
  ASSERT_EQ(rec.epochs.size(), 3u);
  const auto rows = grasp::testing::metrics_rows(o.run_dir);
  const std::string csv = grasp::testing::slurp(o.run_dir / "metrics.csv");
  std::vector<std::string> header;
  {
    std::stringstream h(csv.substr(0, csv.find('\n')));
    for (std::string cell; std::getline(h, cell, ',');) header.push_back(cell);
  }
  ASSERT_EQ(rows.size(), 3u);
  for (size_t e = 0; e < 3; ++e) {
    const EpochReport& r = rec.epochs[e];
    EXPECT_EQ(r.epoch, static_cast<int>(e));
    EXPECT_EQ(r.epochs, 3);
    EXPECT_NE(r.text.find("epoch " + std::to_string(e + 1) + "/3: loss "), std::string::npos) << r.text;
    ASSERT_EQ(r.row.size(), header.size());  // every column is measured every epoch here
    for (size_t c = 0; c < header.size(); ++c) {
      EXPECT_EQ(r.row[c].first, header[c]);
      const bool timing = header[c] == "seconds" || header[c] == "images_per_s";  // written %.2f / %.3f
      EXPECT_NEAR(r.row[c].second, std::stod(rows[e][c]), timing ? 0.0051 : 1e-5 * (1 + std::abs(r.row[c].second)))
          << header[c];
    }
    EXPECT_EQ(column(r, "epoch"), e + 1.0);
  }
  EXPECT_EQ(rec.epochs[static_cast<size_t>(s.best_epoch)].best, true);
  const bool shape_said = std::any_of(rec.messages.begin(), rec.messages.end(), [](const std::string& m) {
    return m.rfind("train: ginnet, 71 train / 3 val / 1 test images", 0) == 0;
  });
  EXPECT_TRUE(shape_said) << ::testing::PrintToString(rec.messages);
}

TEST(RunObserver, FalseAfterAnEpochStopsWithAResumableCheckpoint) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("observer-stop");
  const TrainConfig cfg = grasp::testing::tiny_config(root, {"train.epochs=3"});
  RunOptions straight;
  straight.run_dir = tmp.dir / "straight";
  run_training(cfg, straight);

  Recorder rec;
  rec.stop_after = 0;
  RunOptions o;
  o.run_dir = tmp.dir / "stopped";
  o.observer = &rec;
  const RunSummary s = run_training(cfg, o);
  EXPECT_TRUE(s.interrupted);
  EXPECT_EQ(s.epochs_done, 1);
  EXPECT_EQ(rec.epochs.size(), 1u);
  EXPECT_EQ(rec.steps.size(), 2u);  // nothing of epoch 2 ran
  EXPECT_FALSE(std::filesystem::exists(o.run_dir / "test_eval.json"));  // not tested: not finished
  EXPECT_NE(rec.messages.back().find("stopped after epoch 1"), std::string::npos) << rec.messages.back();

  Recorder rest;
  o.observer = &rest;
  o.resume = true;
  const RunSummary r = run_training(cfg, o);
  EXPECT_FALSE(r.interrupted);
  EXPECT_EQ(rest.epochs.size(), 2u);
  EXPECT_TRUE(std::filesystem::exists(o.run_dir / "test_eval.json"));
  EXPECT_EQ(grasp::testing::losses_of(o.run_dir), grasp::testing::losses_of(straight.run_dir));
}

TEST(RunObserver, FalseAfterTheLastEpochStillEndsTheRunWithItsTest) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("observer-last");
  Recorder rec;
  rec.stop_after = 1;
  RunOptions o;
  o.run_dir = tmp.dir / "run";
  o.observer = &rec;
  const RunSummary s = run_training(grasp::testing::tiny_config(root, {}), o);  // 2 epochs
  EXPECT_FALSE(s.interrupted);
  EXPECT_TRUE(std::filesystem::exists(o.run_dir / "test_eval.json"));
}

TEST(RunObserver, TheThreadCountIsPutBackAfterARun) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("observer-threads");
  const int before = omp_get_max_threads();
  int during = -1;
  RunOptions o;
  o.run_dir = tmp.dir / "run";
  o.after_step = [&](int, int) { during = omp_get_max_threads(); };
  const int asked = before == 1 ? 2 : 1;
  run_training(grasp::testing::tiny_config(root, {"train.threads=" + std::to_string(asked)}), o);
  EXPECT_EQ(during, asked);
  EXPECT_EQ(omp_get_max_threads(), before);
}
