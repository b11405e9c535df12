// Training learns: a fixed 8-image overfit probe whose loss must fall and whose grasps must become
// right on the images it trained on. A trainer that skips the optimizer step, or runs at lr 0,
// fails it (checked by hand: see the issue note).
#include <gtest/gtest.h>

#include <filesystem>

#include "data/synth_scene.h"
#include "data/synth_writer.h"
#include "support/run_dir.h"
#include "train/config.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::metrics_rows;
using grasp::testing::Scratch;

// 8 synthetic scenes (seed 5), 96 px crops, no augmentation, GI-NNet at channel size 16, Adam 3e-3,
// 20 x 10 steps of the whole set; the loss and the test split are those same 8 images.
// Measured (one thread): loss 1.218 -> 0.093 (13x), 5/8 right; thresholds 5x and 4/8.
TEST(Learning, EightImageProbeLossFallsAndItsGraspsBecomeRight) {
  Scratch tmp("learning_probe");
  for (int k = 0; k < 8; ++k) data::write_cornell_sample(tmp.dir / "data/01", 100 + k, data::generate_synth_sample(5, k));
  const TrainConfig c = parse_config(
      "model: {arch: ginnet, input_channels: 4, channel_size: 16}\n"
      "data: {dataset: synthetic, split: all, val_fraction: 0, output_size: 96, target_quality: box,"
      " target_width_scale: 150}\n"
      "augment: {preset: none}\n"
      "train: {epochs: 20, batch_size: 8, steps_per_epoch: 10, seed: 7, threads: 1}\n"
      "optim: {name: adam, lr: 0.003}\n"
      "loss: {kind: smooth_l1, beta: 1.0, grasp_pixel_weight: 10, angle_width_on_grasps: true}\n",
      "probe.yaml", {"data.root=" + (tmp.dir / "data").string()});
  RunOptions o;
  o.run_dir = tmp.dir / "run";
  const RunSummary s = run_training(c, o);
  const auto rows = metrics_rows(o.run_dir);
  ASSERT_EQ(rows.size(), 20u);
  const double first = std::stod(rows.front().at(3)), last = std::stod(rows.back().at(3));
  EXPECT_LT(last, first / 5) << "training loss " << first << " -> " << last;
  EXPECT_EQ(s.test_images, 8);
  EXPECT_GE(s.test_correct, 4) << "right grasps on the 8 trained images";
}
