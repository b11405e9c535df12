// Training options that must change a run: early stopping, weight decay, val_every, max_val_images.
// Each test fails if the trainer ignored its option.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "common/safetensors.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"
#include "train/trainer.h"
#include "support/tiny_config.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::metrics_rows;
using grasp::testing::Scratch;
using grasp::testing::slurp;

namespace {

using grasp::testing::tiny_config;

RunSummary train_in(const std::filesystem::path& dir, const TrainConfig& c) {
  RunOptions o;
  o.run_dir = dir;
  return run_training(c, o);
}

// The metrics.csv column `name` of every row ("" where it was not measured).
std::vector<std::string> column(const std::filesystem::path& run, const std::string& name) {
  const std::string csv = slurp(run / "metrics.csv");
  std::stringstream header(csv.substr(0, csv.find('\n')));
  size_t col = 0, at = 0;
  for (std::string cell; std::getline(header, cell, ','); ++at)
    if (cell == name) col = at;
  std::vector<std::string> out;
  for (const auto& row : metrics_rows(run)) out.push_back(col < row.size() ? row[col] : "");
  return out;
}

double sum_of_squares(const std::filesystem::path& checkpoint) {
  double s = 0;
  for (const auto& [name, t] : read_safetensors(checkpoint).tensors)
    if (name.rfind("optim.", 0) != 0 && name.find("running_") == std::string::npos && t.dtype == "F32")
      for (float v : t.to_f32()) s += double(v) * v;
  return s;
}

}  // namespace

// GG-CNN has no BatchNorm: at lr 1e-12 (Adam steps of 1e-12, below the weights' float spacing)
// nothing changes, the validation score never improves after the first epoch, and patience 2 ends
// a 6-epoch run after epoch 3.
TEST(TrainingOptions, EarlyStoppingEndsTheRunAfterPatienceEpochsWithoutImprovement) {
  GRASP_SHARED_FILE(root, "data/cornell");
  Scratch tmp("early_stop");
  const RunSummary s = train_in(tmp.dir, tiny_config(root, {"model.arch=ggcnn", "model.input_channels=1", "optim.lr=1e-12",
                                                     "schedule.name=constant", "train.epochs=6",
                                                     "train.early_stopping_patience=2"}));
  EXPECT_TRUE(s.early_stopped);
  EXPECT_EQ(s.epochs_done, 3);
  EXPECT_EQ(s.best_epoch, 0);
  EXPECT_EQ(metrics_rows(tmp.dir).size(), 3u);
  EXPECT_NE(slurp(tmp.dir / "train.log").find("early stop: no validation improvement for 2 epochs"), std::string::npos);
}

// SGD with a strong L2 decay shrinks the weights: after 4 steps their sum of squares is below that
// of the same run without decay, and the checkpoints differ.
TEST(TrainingOptions, WeightDecayShrinksTheWeights) {
  GRASP_SHARED_FILE(root, "data/cornell");
  Scratch tmp("weight_decay");
  const std::vector<std::string> sgd = {"optim.name=sgd", "optim.lr=0.01", "optim.momentum=0"};
  auto with = [&](std::vector<std::string> extra) {
    extra.insert(extra.end(), sgd.begin(), sgd.end());
    return tiny_config(root, extra);
  };
  train_in(tmp.dir / "plain", with({}));
  train_in(tmp.dir / "decay", with({"optim.weight_decay=5"}));
  const double plain = sum_of_squares(tmp.dir / "plain/checkpoints/last.safetensors");
  const double decay = sum_of_squares(tmp.dir / "decay/checkpoints/last.safetensors");
  // 4 steps of p <- p - lr (g + 5 p) shrink by about (1 - 0.05)^4 = 0.81 in norm, 0.66 in squares.
  EXPECT_LT(decay, 0.8 * plain) << "plain " << plain << ", decay " << decay;
  EXPECT_GT(decay, 0.5 * plain) << "plain " << plain << ", decay " << decay;
}

// val_every 2 over 3 epochs: validation after epochs 2 and 3 (the last always), not after epoch 1.
TEST(TrainingOptions, ValEverySkipsValidationBetweenItsEpochs) {
  GRASP_SHARED_FILE(root, "data/cornell");
  Scratch tmp("val_every");
  train_in(tmp.dir, tiny_config(root, {"train.epochs=3", "train.val_every=2"}));
  const auto loss = column(tmp.dir, "val_loss");
  ASSERT_EQ(loss.size(), 3u);
  EXPECT_EQ(loss[0], "");
  EXPECT_NE(loss[1], "");
  EXPECT_NE(loss[2], "");
}

// max_val_images 1 of the 3 validation images: every validation counts one image.
TEST(TrainingOptions, MaxValImagesCapsTheValidationSet) {
  GRASP_SHARED_FILE(root, "data/cornell");
  Scratch tmp("max_val");
  train_in(tmp.dir / "all", tiny_config(root, {"train.epochs=1"}));
  train_in(tmp.dir / "one", tiny_config(root, {"train.epochs=1", "train.max_val_images=1"}));
  EXPECT_EQ(column(tmp.dir / "all", "val_images"), (std::vector<std::string>{"3"}));
  EXPECT_EQ(column(tmp.dir / "one", "val_images"), (std::vector<std::string>{"1"}));
}
