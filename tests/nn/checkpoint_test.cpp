// Checkpoint round trip (bit-exact), metadata, strict loading errors, and the Python-readable layout.
#include "nn/checkpoint.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "common/check.h"
#include "nn/loss.h"
#include "nn/models/factory.h"
#include "nn/serialize.h"
#include "support/scratch.h"

using namespace grasp;
using namespace grasp::nn;

static ModelConfig small_ginnet() {
  ModelConfig c;
  c.channel_size = 8;
  c.input_channels = 4;
  return c;
}

TEST(Checkpoint, SaveLoadRoundTripIsBitExactWithOptimizerState) {
  manual_seed(3);
  auto model = make_model(small_ginnet());
  Adam adam(model->named_parameters(), AdamOptions{});
  std::mt19937_64 gen(1);
  ag::Tensor x = ag::Tensor::randn({2, 4, 32, 32}, gen), t = ag::Tensor::uniform({2, 4, 32, 32}, gen, 0, 1);
  grasp_loss(model->forward(x), t).total.backward();
  adam.step();
  CheckpointMeta meta;
  meta.model = model->config;
  meta.step = 1;
  meta.epoch = 0;
  meta.config_yaml = "train:\n  epochs: 1\n";
  const grasp::testing::Scratch scratch("ckpt_roundtrip");
  const auto path = scratch / "a.safetensors";
  save_checkpoint(path, *model, &adam, meta);
  CheckpointMeta back;
  auto loaded = load_model(path, {}, &back);
  EXPECT_EQ(back.model.channel_size, 8);
  EXPECT_EQ(back.step, 1);
  EXPECT_EQ(back.config_yaml, meta.config_yaml);
  const auto a = model->state_dict(), b = loaded->state_dict();
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].first, b[i].first);
    EXPECT_EQ(a[i].second.to_vector(), b[i].second.to_vector()) << a[i].first;
  }
  Adam adam2(loaded->named_parameters(), AdamOptions{});
  load_optimizer_state(path, adam2);
  EXPECT_EQ(adam2.steps(), 1);
  // num_batches_tracked is stored as I64, as PyTorch does
  const auto file = read_safetensors(path);
  EXPECT_EQ(file.at("bn1.num_batches_tracked").dtype, "I64");
  EXPECT_EQ(file.at("conv1.weight").dtype, "F32");
  EXPECT_TRUE(file.contains("optim.step"));
  EXPECT_TRUE(file.contains("optim.conv1.weight.exp_avg"));
}

TEST(Checkpoint, StrictLoadNamesMissingUnexpectedAndMismatchedKeys) {
  auto model = make_model(small_ginnet());
  SafeTensorsFile f;
  f.tensors = stored_state(*model);
  f.tensors.erase("conv2.weight");
  std::vector<float> junk(3, 0.f);
  f.tensors["extra.weight"] = StoredTensor::from_f32({3}, junk.data());
  f.tensors["conv1.bias"] = StoredTensor::from_f32({3}, junk.data());
  const grasp::testing::Scratch scratch("ckpt_strict");
  const auto path = scratch / "bad.safetensors";
  write_safetensors(path, f);
  try {
    load_model(path, {.arch = std::string("ginnet")});
    FAIL();
  } catch (const Error& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("conv2.weight"), std::string::npos) << msg;
    EXPECT_NE(msg.find("extra.weight"), std::string::npos) << msg;
    EXPECT_NE(msg.find("conv1.bias: file [3], model [8]"), std::string::npos) << msg;
  }
}

TEST(Checkpoint, TruncatedFileGivesAClearError) {
  auto model = make_model(small_ginnet());
  const grasp::testing::Scratch scratch("ckpt_truncated");
  const auto path = scratch / "trunc.safetensors";
  save_checkpoint(path, *model, nullptr, CheckpointMeta{.model = model->config});
  const auto size = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, size / 2);
  try {
    load_model(path);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("truncated"), std::string::npos) << e.what();
  }
}
