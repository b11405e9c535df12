// Test helper: the smallest GI-NNet training config on a 75-image Cornell folder (seconds a run).
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "train/config.h"

namespace grasp::testing {

// 71 training, 3 validation images, 1 test image; two epochs of two steps of 2; `sets` are --set
// overrides on top (data.root is added).
inline train::TrainConfig tiny_config(const std::filesystem::path& root, std::vector<std::string> sets) {
  sets.push_back("data.root=" + root.string());
  return train::parse_config(
      "model: {arch: ginnet, channel_size: 4}\n"
      "data: {split: 'fold:1/75', val_fraction: 0.03}\n"
      "augment: {preset: none}\n"
      "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 11, threads: 1}\n",
      "tiny.yaml", sets);
}

}  // namespace grasp::testing
