// train.precision: bf16 training falls like fp32's, keeps float32 checkpoints and restores fp32 afterwards.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>

#include "autograd/kernels/bgemm.h"
#include "autograd/kernels/conv.h"
#include "common/check.h"
#include "common/safetensors.h"
#include "data/synth_scene.h"
#include "data/synth_writer.h"
#include "support/run_dir.h"
#include "train/config.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;
using grasp::testing::metrics_rows;
using grasp::testing::Scratch;
using grasp::testing::slurp;

namespace {

// The learning probe's 8 synthetic scenes and model (learning_test.cpp), 6 epochs of 4 steps.
TrainConfig probe_config(const std::filesystem::path& data, const std::string& precision) {
  return parse_config(
      "model: {arch: ginnet, input_channels: 4, channel_size: 16}\n"
      "data: {dataset: synthetic, split: all, val_fraction: 0, output_size: 96, target_quality: box,"
      " target_width_scale: 150}\n"
      "augment: {preset: none}\n"
      "train: {epochs: 6, batch_size: 8, steps_per_epoch: 4, seed: 7, threads: 1}\n"
      "optim: {name: adam, lr: 0.003}\n"
      "loss: {kind: smooth_l1, beta: 1.0, grasp_pixel_weight: 10, angle_width_on_grasps: true}\n",
      "probe.yaml", {"data.root=" + data.string(), "train.precision=" + precision});
}

std::vector<double> train_losses(const std::filesystem::path& run) {
  std::vector<double> v;
  for (const auto& row : metrics_rows(run)) v.push_back(std::stod(row.at(3)));
  return v;
}

}  // namespace

TEST(TrainPrecision, Bf16LossFallsAndStaysCloseToFp32) {
  if (!kernels::cpu_has_bf16()) GTEST_SKIP() << "this CPU has no AVX512_BF16: train.precision bf16 cannot run here";
  Scratch tmp("train_precision");
  for (int k = 0; k < 8; ++k) data::write_cornell_sample(tmp.dir / "data/01", 100 + k, data::generate_synth_sample(5, k));
  std::vector<double> loss[2];
  const char* names[2] = {"fp32", "bf16"};
  for (int i = 0; i < 2; ++i) {
    RunOptions o;
    o.run_dir = tmp.dir / names[i];
    run_training(probe_config(tmp.dir / "data", names[i]), o);
    EXPECT_EQ(kernels::conv_precision(), kernels::ConvPrecision::fp32) << "the run restores the process's precision";
    loss[i] = train_losses(o.run_dir);
    ASSERT_EQ(loss[i].size(), 6u) << names[i];
    EXPECT_NE(slurp(o.run_dir / "config.yaml").find(std::string("precision: ") + names[i]), std::string::npos);
    // Checkpoints are unchanged: float32 weights, optimizer state and statistics.
    for (const auto& [key, t] : read_safetensors(o.run_dir / "checkpoints/last.safetensors").tensors)
      if (t.dtype != "I64") {
        EXPECT_EQ(t.dtype, "F32") << key;
      }
  }
  EXPECT_LT(loss[1].back(), loss[1].front() / 2) << "bf16 training loss " << loss[1].front() << " -> " << loss[1].back();
  for (size_t e = 0; e < loss[0].size(); ++e)
    EXPECT_NEAR(loss[1][e], loss[0][e], 0.05 * loss[0][e]) << "epoch " << e + 1 << ": bf16 against fp32";
  EXPECT_NE(loss[1], loss[0]) << "bf16 ran (the losses cannot be float32's to the last bit)";
}

TEST(TrainPrecision, Bf16WithoutTheInstructionsIsOneLineAndWritesNothing) {
  ASSERT_EQ(std::getenv("GRASP_PRETEND_NO_BF16"), nullptr) << "run this test without GRASP_PRETEND_NO_BF16";
  Scratch tmp("train_precision_no_bf16");
  RunOptions o;
  o.run_dir = tmp.dir / "run";
  setenv("GRASP_PRETEND_NO_BF16", "1", 1);
  std::string message;
  try {
    run_training(probe_config(tmp.dir / "data", "bf16"), o);
  } catch (const Error& e) {
    message = e.what();
  }
  unsetenv("GRASP_PRETEND_NO_BF16");
  EXPECT_NE(message.find("AVX512_BF16"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), std::string::npos) << message;
  EXPECT_FALSE(std::filesystem::exists(o.run_dir)) << "nothing written before the precision is checked";
  EXPECT_EQ(kernels::conv_precision(), kernels::ConvPrecision::fp32);
}
