// What a newcomer meets first: a config run from another folder, a failed start that leaves nothing,
// and errors that say what to do ("did you mean", the file's real type, the command to use instead).
#include <gtest/gtest.h>

#include <fstream>

#include "support/cli_run.h"
#include "support/shared.h"

namespace {

namespace fs = std::filesystem;
using grasp::testing::CliRun;
using grasp::testing::run_command;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::expect_one_line_error;

// project/{data, configs/tiny.yaml} with the config naming its data as ../data.
fs::path tiny_project(const Scratch& s) {
  const fs::path data = s / "project/data";
  EXPECT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 6 --seed 2").code, 0);
  fs::create_directories(s / "project/configs");
  std::ofstream(s / "project/configs/tiny.yaml")
      << "model: {arch: ginnet, channel_size: 4}\n"
         "data: {root: ../data, dataset: synthetic, output_size: 32, val_fraction: 0}\n"
         "augment: {preset: none}\n"
         "train: {epochs: 1, batch_size: 2, steps_per_epoch: 1, seed: 1, threads: 1}\n";
  return s / "project/configs/tiny.yaml";
}

}  // namespace

// The config's relative data.root is relative to the config file, not to where grasp runs; the run
// folder's config.yaml says it relative to the run folder (a path the user gave as absolute would
// stay absolute), so --resume from anywhere finds it too.
TEST(FirstHour, AConfigRunFromAnotherFolderTrainsAndItsRunFolderResumesFromAnywhere) {
  Scratch s("first_config");
  const fs::path cfg = tiny_project(s);
  fs::create_directories(s / "elsewhere");
  const fs::path run = s / "elsewhere/run";
  ASSERT_TRUE(fs::exists(cfg));
  const CliRun r = run_command(s, "cd " + (s / "elsewhere").string() + " && " + GRASP_BINARY +
                                      " train ../project/configs/tiny.yaml --out run --quiet");
  ASSERT_EQ(r.code, 0) << r.err;
  ASSERT_TRUE(fs::exists(run / "checkpoints/best.safetensors")) << r.err;
  const std::string written = grasp::testing::slurp(run / "config.yaml");
  EXPECT_NE(written.find("root: ../../project/data"), std::string::npos) << written;
  const CliRun again = run_command(s, "cd / && " + std::string(GRASP_BINARY) + " train --resume " + run.string());
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_NE(again.err.find("already finished"), std::string::npos) << again.err;
}

// Every wrong path at once, each with its key, and a failed start leaves no run folder.
TEST(FirstHour, MissingPathsAreNamedTogetherAndAFailedStartLeavesNoFolder) {
  Scratch s("first_paths");
  const fs::path cfg = tiny_project(s);
  const fs::path run = s / "run";
  const CliRun two = run_grasp(s, "train " + cfg.string() + " --set model.arch=rginnet --set model.input_channels=3" +
                                      " --set model.vqvae_checkpoint=" + (s / "vq.safetensors").string() +
                                      " --set data.root=" + (s / "project/dta").string() + " --out " + run.string());
  expect_one_line_error(two, "2 paths are wrong: key 'data.root': ");
  EXPECT_NE(two.err.find("(did you mean '" + (s / "project/data").string() + "'?)"), std::string::npos) << two.err;
  EXPECT_NE(two.err.find("key 'model.vqvae_checkpoint': "), std::string::npos) << two.err;
  EXPECT_FALSE(fs::exists(run));
  // A failure after the folder was made (no labelled image is left): the folder goes too.
  const CliRun labels = run_grasp(s, "train " + cfg.string() + " --set data.labels=train:0.01:1 --out " + run.string());
  expect_one_line_error(labels, "label spec \"train:0.01:1\"");
  EXPECT_FALSE(fs::exists(run)) << "a run that failed before its first step left " << run;
  // A folder the user made is never removed.
  fs::create_directories(run);
  std::ofstream(run / "notes.txt") << "mine";
  EXPECT_EQ(run_grasp(s, "train " + cfg.string() + " --set data.labels=train:0.01:1 --out " + run.string()).code, 2);
  EXPECT_TRUE(fs::exists(run / "notes.txt"));
}

TEST(FirstHour, TyposGetTheClosestNameOfTheCommandOptionKeyOrFile) {
  Scratch s("first_typos");
  const CliRun command = run_grasp(s, "trian");
  EXPECT_EQ(command.code, 1);
  EXPECT_NE(command.err.find("unknown command 'trian' (did you mean 'train'?)"), std::string::npos) << command.err;
  const CliRun option = run_grasp(s, "predict --chekpoint x.safetensors --rgb x.png");
  EXPECT_EQ(option.code, 1);
  EXPECT_NE(option.err.find("unknown option '--chekpoint' (did you mean '--checkpoint'?)"), std::string::npos) << option.err;
  const fs::path cfg = tiny_project(s);
  expect_one_line_error(run_grasp(s, "train " + cfg.string() + " --set train.epoch=3 --print-config"),
                  "--set 'train.epoch=3': unknown key 'train.epoch' (did you mean 'train.epochs'?)");
  const fs::path model = fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornell75.safetensors";
  const fs::path typo = fs::path(GRASP_SOURCE_DIR) / "models/ginnet_cornel75.safetensors";
  expect_one_line_error(run_grasp(s, "predict --checkpoint " + typo.string() + " --rgb x.png"),
                  "(did you mean '" + model.string() + "'?)");
  expect_one_line_error(run_grasp(s, "train " + (s / "project/configs/tiyn.yaml").string()),
                  "(did you mean '" + cfg.string() + "'?)");
}

// The file is named for what it is, and the command that reads it is named.
TEST(FirstHour, WrongFilesAreNamedForWhatTheyAre) {
  GRASP_SHARED_FILE(rgb, "data/cornell/01/pcd0100r.png");
  GRASP_SHARED_FILE(depth, "data/cornell/01/pcd0100d.tiff");
  Scratch s("first_files");
  const fs::path models = fs::path(GRASP_SOURCE_DIR) / "models";
  const std::string ginnet = (models / "ginnet_cornell75.safetensors").string();
  const std::string images = " --rgb " + rgb.string() + " --depth " + depth.string();
  expect_one_line_error(run_grasp(s, "predict --checkpoint " + rgb.string() + images),
                  "pcd0100r.png: is a PNG image, not a model checkpoint");
  expect_one_line_error(run_grasp(s, "predict --checkpoint " + (models / "vqvae_cornell75.safetensors").string() + images),
                  "is a VQ-VAE (it reconstructs images and predicts no grasps): use grasp reconstruct");
  expect_one_line_error(run_grasp(s, "predict --checkpoint " + ginnet + " --arch grconvnet" + images),
                  "holds a 'ginnet' model (its metadata), not a 'grconvnet' one: leave --arch out");
  const CliRun swapped = run_grasp(s, "predict --checkpoint " + ginnet + " --rgb " + depth.string() + " --depth " + rgb.string());
  expect_one_line_error(swapped, "expected an 8-bit colour image, got a 32-bit float single-channel image: this looks like a depth image");
  EXPECT_EQ(swapped.err.find("OpenCV"), std::string::npos) << swapped.err;  // no library jargon
  const CliRun colour_depth = run_grasp(s, "predict --checkpoint " + ginnet + " --rgb " + rgb.string() + " --depth " + rgb.string());
  expect_one_line_error(colour_depth, "got an 8-bit 3-channel image: this looks like a colour image");
}
