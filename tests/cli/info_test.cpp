// Runs `grasp info`: JSON totals and layer lists of every architecture, the table, and bad input.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;

CliRun run_grasp(const std::string& args) {
  const grasp::testing::Scratch scratch("info");
  return grasp::testing::run_grasp(scratch, args);
}

nlohmann::json info_json(const std::string& args) {
  const CliRun r = run_grasp("info " + args + " --json");
  EXPECT_EQ(r.code, 0) << r.err;
  return nlohmann::json::parse(r.out);
}

std::vector<std::string> layer_names(const nlohmann::json& j) {
  std::vector<std::string> names;
  for (const auto& l : j["layers"]) names.push_back(l["name"]);
  return names;
}

const nlohmann::json& layer(const nlohmann::json& j, const std::string& name) {
  for (const auto& l : j["layers"])
    if (l["name"] == name) return l;
  ADD_FAILURE() << "no layer " << name;
  static const nlohmann::json none;
  return none;
}

}  // namespace

TEST(InfoCli, GINNetJson) {
  const auto j = info_json("--arch ginnet");
  EXPECT_EQ(j["arch"], "ginnet");
  EXPECT_EQ(j["total_params"], 592300);
  const auto names = layer_names(j);
  ASSERT_FALSE(names.empty());
  EXPECT_EQ(names.front(), "conv1");
  EXPECT_EQ(names.back(), "width_output");
  EXPECT_EQ(layer(j, "conv3")["output_shape"], nlohmann::json({1, 128, 56, 56}));
  EXPECT_EQ(layer(j, "conv5")["output_shape"], nlohmann::json({1, 32, 225, 225}));
  EXPECT_EQ(layer(j, "pos_output")["output_shape"], nlohmann::json({1, 1, 224, 224}));
  EXPECT_EQ(layer(j, "inception1")["params"], 33704);
  EXPECT_EQ(layer(j, "inception1")["type"], "InceptionBlock");
  int64_t sum = 0;
  for (const auto& l : j["layers"]) sum += l["params"].get<int64_t>();
  EXPECT_EQ(sum, 592300);  // every parameter belongs to exactly one top-level layer
}

TEST(InfoCli, OtherArchitectureTotals) {
  EXPECT_EQ(info_json("--arch ginnet --input-channels 3 --input-size 64")["total_params"], 589708);
  EXPECT_EQ(info_json("--arch grconvnet --channel-size 16 --input-size 64")["total_params"], 479156);
  const auto gg = info_json("--arch ggcnn");
  EXPECT_EQ(gg["total_params"], 62420);
  EXPECT_EQ(gg["outputs"]["width"], nlohmann::json({1, 1, 224, 224}));
  EXPECT_EQ(info_json("--arch ggcnn --input-size 300")["outputs"]["pos"], nlohmann::json({1, 1, 300, 300}));
  const auto vq = info_json("--arch vqvae --input-size 64");
  EXPECT_EQ(vq["total_params"], 363840 + 8256 + 289987);
  EXPECT_EQ(layer_names(vq), (std::vector<std::string>{"_encoder", "_pre_vq_conv", "_vq_vae", "_decoder"}));
  EXPECT_EQ(layer(vq, "_vq_vae")["output_shape"], nlohmann::json({1, 64, 16, 16}));
  EXPECT_EQ(vq["outputs"]["reconstruction"], nlohmann::json({1, 3, 64, 64}));
}

TEST(InfoCli, RGINNetCountsOnlyTrainableParameters) {
  const auto j = info_json("--arch rginnet --input-size 64");
  EXPECT_EQ(j["total_params"], 879695);
  EXPECT_EQ(j["frozen_params"], 363840 + 8256);
  EXPECT_EQ(layer(j, "vqvae._encoder")["trainable_params"], 0);
  EXPECT_EQ(layer(j, "vqvae._decoder")["trainable_params"], 289987);
  EXPECT_EQ(layer(j, "ginnet.conv1")["params"], 3 * 32 * 81 + 32);
  EXPECT_EQ(layer(j, "ginnet.pos_output")["output_shape"], nlohmann::json({1, 1, 64, 64}));
}

TEST(InfoCli, NestedLayersWithDepth) {
  const auto j = info_json("--arch vqvae --input-size 32 --depth 5");
  const auto names = layer_names(j);
  const auto at = [&](const std::string& n) { return std::find(names.begin(), names.end(), n) - names.begin(); };
  ASSERT_LT(at("_encoder._residual_stack._layers.0._block.1"), static_cast<long>(names.size()));
  EXPECT_LT(at("_encoder"), at("_encoder._conv_1"));  // parents listed before their children
  EXPECT_LT(at("_encoder._residual_stack"), at("_encoder._residual_stack._layers.0"));
  EXPECT_EQ(layer(j, "_encoder._residual_stack._layers.0._block.1")["params"], 128 * 32 * 9);
}

TEST(InfoCli, TableAndErrors) {
  const CliRun table = run_grasp("info --arch ggcnn --input-size 48");
  ASSERT_EQ(table.code, 0) << table.err;
  EXPECT_NE(table.out.find("trainable parameters: 62420"), std::string::npos) << table.out;
  EXPECT_NE(table.out.find("convt3"), std::string::npos);
  const CliRun bad = run_grasp("info --arch resnet");
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("unknown architecture 'resnet'"), std::string::npos) << bad.err;
  const CliRun rgbd = run_grasp("info --arch rginnet --input-channels 4 --input-size 32");
  EXPECT_EQ(rgbd.code, 2);
  EXPECT_NE(rgbd.err.find("input_channels must be 3"), std::string::npos) << rgbd.err;
}
