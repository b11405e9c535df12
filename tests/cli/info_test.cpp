// Runs `grasp info`: JSON totals and layer lists of every architecture, the table, bad input, and a
// checkpoint's metadata (trained here, foreign, imported).
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/safetensors.h"
#include "nn/checkpoint.h"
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

namespace {

// FNV-1a 64 of `text` as 16 hex digits: what `info` calls the config hash, computed here independently.
std::string fnv1a_hex(const std::string& text) {
  uint64_t h = 0xCBF29CE484222325ull;
  for (unsigned char c : text) h = (h ^ c) * 0x100000001B3ull;
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

size_t lines_starting(const std::string& text, const std::string& prefix) {
  size_t n = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) n += line.rfind(prefix, 0) == 0;
  return n;
}

bool has_line(const std::string& text, const std::string& want) {
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);)
    if (line == want) return true;
  return false;
}

}  // namespace

// A tiny trained run, then the same weights without our metadata and as if imported: `info
// --checkpoint` shows what the file and the run folder record, before the layer table.
TEST(InfoCli, CheckpointShowsItsMetadata) {
  const grasp::testing::Scratch s("info_ckpt");
  const fs::path data = s / "data", run = s / "run", cfg = s / "tiny.yaml";
  ASSERT_EQ(grasp::testing::run_grasp(s, "synth --out " + data.string() + " --n 6 --seed 2").code, 0);
  std::ofstream(cfg) << "model: {arch: ginnet, channel_size: 4}\n"
                        "data: {root: '" << data.string() << "', dataset: synthetic, output_size: 32, split: 'seq:0.5', "
                        "val_fraction: 0.34}\n"
                        "augment: {preset: none}\n"
                        "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1, threads: 1}\n";
  const CliRun train = grasp::testing::run_grasp(s, "train " + cfg.string() + " --quiet --out " + run.string());
  ASSERT_EQ(train.code, 0) << train.err;
  const fs::path last = run / "checkpoints" / "last.safetensors";
  const std::string hash = fnv1a_hex(grasp::read_safetensors(last).metadata.at("config"));
  const std::string split = grasp::testing::slurp(run / "split.txt");
  const size_t n_train = lines_starting(split, "train "), n_test = lines_starting(split, "test ");
  ASSERT_EQ(n_test, 3u) << split;  // seq:0.5 of 6

  const CliRun table = run_grasp("info --checkpoint " + last.string());
  ASSERT_EQ(table.code, 0) << table.err;
  const std::string& t = table.out;
  EXPECT_TRUE(has_line(t, "checkpoint: " + last.string())) << t;
  EXPECT_TRUE(has_line(t, std::string("  source: trained here by grasp ") + GRASP_VERSION)) << t;
  EXPECT_TRUE(has_line(t, "  epoch: 2 completed, step: 4")) << t;
  EXPECT_TRUE(has_line(t, "  config: hash " + hash + " (FNV-1a 64 of the config text stored in the checkpoint)")) << t;
  EXPECT_TRUE(has_line(t, "  data: root " + data.string() + " (synthetic), split seq:0.5, labels all")) << t;
  EXPECT_TRUE(has_line(t, "  model: ginnet, 4 input channels")) << t;
  EXPECT_TRUE(has_line(t, "  split: " + std::to_string(n_train) + " train + " + std::to_string(3 - n_train) +
                              " validation, 3 test (" + (run / "split.txt").string() + ", val_ids.txt)"))
      << t;
  EXPECT_NE(t.find("  input: depth, R, G, B (32 x 32, data.output_size); depth in metres"), std::string::npos) << t;
  EXPECT_LT(t.find("  input: "), t.find("ginnet: input [1, 4, 224, 224]")) << "the metadata comes before the layers\n" << t;

  const auto j = info_json("--checkpoint " + last.string());
  ASSERT_TRUE(j.contains("checkpoint")) << j.dump(2);
  const auto& c = j["checkpoint"];
  EXPECT_EQ(j["arch"], "ginnet");  // the layer summary is still there
  EXPECT_EQ(c["source"], "trained");
  EXPECT_EQ(c["grasp_version"], GRASP_VERSION);
  EXPECT_EQ(c["epoch"], 2);
  EXPECT_EQ(c["step"], 4);
  EXPECT_EQ(c["config_hash"], hash);
  EXPECT_EQ(c["config"]["data.split"], "seq:0.5");
  EXPECT_EQ(c["config"]["data.root"], data.string());
  EXPECT_EQ(c["model"]["arch"], "ginnet");
  EXPECT_EQ(c["model"]["input_channels"], 4);
  EXPECT_EQ(c["split"]["from"], "split.txt");
  EXPECT_EQ(c["split"]["test"], 3);
  EXPECT_EQ(c["input"]["order"], nlohmann::json({"depth", "R", "G", "B"}));

  // A released model: NAME.safetensors with NAME_split.txt beside it (scripts/train_few_label_models.sh).
  fs::create_directories(s / "models");
  fs::copy_file(last, s / "models" / "mine.safetensors");
  fs::copy_file(run / "split.txt", s / "models" / "mine_split.txt");
  const CliRun released = run_grasp("info --checkpoint " + (s / "models" / "mine.safetensors").string());
  ASSERT_EQ(released.code, 0) << released.err;
  EXPECT_TRUE(has_line(released.out, "  split: " + std::to_string(n_train) + " train, 3 test (" +
                                         (s / "models" / "mine_split.txt").string() + ")"))
      << released.out;

  // Without the run's split.txt beside it, the config's split spec is shown.
  fs::remove(run / "split.txt");
  const CliRun changed = run_grasp("info --checkpoint " + last.string());
  ASSERT_EQ(changed.code, 0) << changed.err;
  EXPECT_NE(changed.out.find("  split: data.split seq:0.5, data.labels all (no split.txt beside the checkpoint"),
            std::string::npos)
      << changed.out;

  // The same tensors without our metadata: a foreign file, its architecture guessed from the names.
  grasp::SafeTensorsFile file = grasp::read_safetensors(last);
  file.metadata.clear();
  const fs::path foreign = s / "foreign.safetensors";
  grasp::write_safetensors(foreign, file);
  const CliRun f = run_grasp("info --checkpoint " + foreign.string());
  ASSERT_EQ(f.code, 0) << f.err;
  EXPECT_NE(f.out.find("  source: imported/foreign: a safetensors file without ginnet.cpp metadata"), std::string::npos)
      << f.out;
  EXPECT_TRUE(has_line(f.out, "  model: ginnet, 4 input channels (guessed)")) << f.out;
  EXPECT_TRUE(has_line(f.out, "  config: none recorded")) << f.out;
  EXPECT_EQ(f.out.find("  epoch: "), std::string::npos) << f.out;
  const auto fj = info_json("--checkpoint " + foreign.string());
  EXPECT_EQ(fj["checkpoint"]["source"], "foreign");
  EXPECT_TRUE(fj["checkpoint"]["epoch"].is_null());
  EXPECT_TRUE(fj["checkpoint"]["config_hash"].is_null());

  // Metadata as grasp import-torch writes it: imported, not trained here.
  grasp::nn::CheckpointMeta meta;
  meta.model.arch = "ginnet";
  meta.model.channel_size = 4;
  meta.extra_json = R"({"imported_from": "weights.pt"})";
  grasp::nn::set_checkpoint_meta(file, meta);
  const fs::path imported = s / "imported.safetensors";
  grasp::write_safetensors(imported, file);
  const CliRun im = run_grasp("info --checkpoint " + imported.string());
  ASSERT_EQ(im.code, 0) << im.err;
  EXPECT_NE(im.out.find("  source: imported from the PyTorch file weights.pt by grasp import-torch"), std::string::npos)
      << im.out;
  EXPECT_EQ(info_json("--checkpoint " + imported.string())["checkpoint"]["source"], "imported");
}
