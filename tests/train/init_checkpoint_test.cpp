// model.init_checkpoint (fine-tuning from a pretrained grasp model): its weights, the init_reinit
// layers fresh, the init_freeze layers untouched by training, and one-line errors for what cannot start.
#include <gtest/gtest.h>

#include <filesystem>
#include <map>

#include "common/check.h"
#include "common/safetensors.h"
#include "nn/module.h"
#include "nn/serialize.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"
#include "train/grasp_objective.h"
#include "train/trainer.h"

using namespace grasp;
using namespace grasp::train;
namespace fs = std::filesystem;

namespace {

TrainConfig tiny(const fs::path& root, const std::vector<std::string>& sets = {}) {
  std::vector<std::string> all = {"data.root=" + root.string()};
  all.insert(all.end(), sets.begin(), sets.end());
  return parse_config(
      "model: {arch: ginnet, channel_size: 4}\n"
      "data: {split: 'fold:1/75', val_fraction: 0.03}\n"
      "train: {epochs: 1, batch_size: 2, steps_per_epoch: 2, seed: 11}\n",
      "tiny.yaml", all);
}

std::map<std::string, std::vector<float>> values(const nn::Module& m) {
  std::map<std::string, std::vector<float>> v;
  for (const auto& [name, t] : m.state_dict()) v[name] = t.to_vector();
  return v;
}

std::map<std::string, std::vector<float>> values(const fs::path& checkpoint) {
  std::map<std::string, std::vector<float>> v;
  for (const auto& [name, t] : nn::tensors_with_prefix(read_safetensors(checkpoint)))
    if (name.rfind("optim.", 0) != 0) v[name] = t.to_vector();
  return v;
}

std::string error_of(const TrainConfig& c) {
  try {
    nn::manual_seed(1);
    make_grasp_model(c);
  } catch (const Error& e) {
    return e.what();
  }
  return "no error";
}

}  // namespace

TEST(InitCheckpoint, StartsFromTheCheckpointWithFreshAndFrozenLayersAsNamed) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("init_ckpt");
  RunOptions a;
  a.run_dir = tmp.dir / "pretrained";
  run_training(tiny(root), a);
  const fs::path ckpt = a.run_dir / "checkpoints/last.safetensors";
  const auto trained = values(ckpt);

  const TrainConfig c = tiny(root, {"model.init_checkpoint=" + ckpt.string(), "model.init_reinit=[conv1]",
                                    "model.init_freeze=[conv2, inception1]"});
  nn::manual_seed(5);
  const auto fresh = values(*make_grasp_model(tiny(root)));
  nn::manual_seed(5);
  const auto model = make_grasp_model(c);
  int from_checkpoint = 0, reinitialised = 0;
  for (const auto& [name, v] : values(*model)) {
    SCOPED_TRACE(name);
    if (name.rfind("conv1.", 0) == 0) {
      EXPECT_EQ(v, fresh.at(name)) << "init_reinit keeps the fresh initialisation";
      EXPECT_NE(v, trained.at(name));
      ++reinitialised;
    } else {
      EXPECT_EQ(v, trained.at(name));
      ++from_checkpoint;
    }
  }
  EXPECT_EQ(reinitialised, 2);  // conv1.weight and conv1.bias
  EXPECT_GT(from_checkpoint, 100);
  for (const auto& [name, p] : model->named_parameters()) {
    const bool frozen = name.rfind("conv2.", 0) == 0 || name.rfind("inception1.", 0) == 0;
    EXPECT_EQ(p.requires_grad(), !frozen) << name;
  }

  // Training from it: the frozen layers end as they started, the others move.
  RunOptions b;
  b.run_dir = tmp.dir / "finetuned";
  run_training(c, b);
  const auto tuned = values(b.run_dir / "checkpoints/last.safetensors");
  EXPECT_EQ(tuned.at("conv2.weight"), trained.at("conv2.weight"));
  EXPECT_EQ(tuned.at("inception1.conv_cat1.weight"), trained.at("inception1.conv_cat1.weight"));
  EXPECT_NE(tuned.at("conv3.weight"), trained.at("conv3.weight"));
  EXPECT_NE(tuned.at("conv1.weight"), fresh.at("conv1.weight"));
}

TEST(InitCheckpoint, WhatCannotStartIsOneLineNamingTheKey) {
  GRASP_SHARED_FILE(root, "data/cornell");
  grasp::testing::Scratch tmp("init_ckpt_bad");
  RunOptions a;
  a.run_dir = tmp.dir / "rgbd";
  run_training(tiny(root), a);
  const std::string ckpt = (a.run_dir / "checkpoints/last.safetensors").string();
  EXPECT_NE(error_of(tiny(root, {"model.init_checkpoint=" + ckpt, "model.input_channels=3"}))
                .find("key 'model.init_checkpoint': " + ckpt + " holds a ginnet of 4 input channels, but the config "
                      "trains a ginnet of 3"),
            std::string::npos);
  EXPECT_NE(error_of(tiny(root, {"model.init_checkpoint=" + ckpt, "model.init_freeze=[conv9]"}))
                .find("key 'model.init_freeze': 'conv9' names no layer of this ginnet (its layers: conv1, bn1,"),
            std::string::npos)
      << error_of(tiny(root, {"model.init_checkpoint=" + ckpt, "model.init_freeze=[conv9]"}));
  EXPECT_NE(error_of(tiny(root, {"model.init_checkpoint=" + (tmp.dir / "none.safetensors").string()}))
                .find("none.safetensors does not exist"),
            std::string::npos);
  EXPECT_THROW(tiny(root, {"model.init_reinit=[conv1]"}), Error) << "init_reinit needs init_checkpoint";
  EXPECT_THROW(parse_config("model: {arch: vqvae, input_channels: 3, init_checkpoint: x}\ndata: {root: r}\n", "v.yaml"),
               Error);
}
