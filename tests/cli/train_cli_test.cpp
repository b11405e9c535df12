// Runs `grasp train` as a user does: bad input, --print-config, the progress bar, the reference protocol.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/safetensors.h"
#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;
using grasp::testing::Scratch;

fs::path write_file(const Scratch& s, const std::string& name, const std::string& text) {
  const fs::path p = s.dir / name;
  std::ofstream(p) << text;
  return p;
}

// The number of lines of `text` (a trailing newline does not start a line).
int lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n + (!text.empty() && text.back() != '\n');
}

// `n` synthetic 32 px scenes in `s` and a tiny GI-NNet config over them; `data_keys` and
// `train_keys` are appended to its data and train maps.
fs::path tiny_synthetic_config(const Scratch& s, int n, const std::string& data_keys, const std::string& train_keys) {
  const fs::path data = s.dir / "data";
  EXPECT_EQ(grasp::testing::run_grasp(s, "synth --out " + data.string() + " --n " + std::to_string(n) + " --seed 2").code, 0);
  return write_file(s, "tiny.yaml",
                    "model: {arch: ginnet, channel_size: 4}\n"
                    "data: {root: '" + data.string() + "', dataset: synthetic, output_size: 32" + data_keys + "}\n"
                    "train: {batch_size: 2, seed: 1, " + train_keys + "}\n");
}

}  // namespace

TEST(TrainCli, PrintConfigShowsEveryKeyWithOverridesAndTrainsNothing) {
  const Scratch s("train_print");
  const fs::path cfg = write_file(s, "cfg.yaml", "data:\n  root: somewhere\ntrain:\n  epochs: 3\n");
  const fs::path run = s.dir / "run";
  const CliRun r = grasp::testing::run_grasp(
      s, "train " + cfg.string() + " --set train.epochs=7 --set loss.grasp_pixel_weight=5 --out " + run.string() +
             " --print-config");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("epochs: 7"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("grasp_pixel_weight: 5"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("root: " + (s.dir / "somewhere").string()), std::string::npos) << r.out;  // the file's folder
  for (const char* section : {"model:", "data:", "augment:", "train:", "optim:", "schedule:", "loss:", "eval:"})
    EXPECT_NE(r.out.find(section), std::string::npos) << section << " missing from\n" << r.out;
  EXPECT_FALSE(fs::exists(run)) << "--print-config must not create the run directory";

  // The printed config is itself a config that prints the same.
  const fs::path resolved = write_file(s, "resolved.yaml", r.out);
  const CliRun again = grasp::testing::run_grasp(s, "train " + resolved.string() + " --print-config");
  ASSERT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(again.out, r.out);
}

TEST(TrainCli, ShippedConfigsPrintAsTheyAreResolved) {
  // configs/ginnet_cornell75.yaml is the committed model's recipe: its printed form carries its keys.
  const Scratch s("train_shipped");
  const fs::path cfg = fs::path(GRASP_SOURCE_DIR) / "configs" / "ginnet_cornell75.yaml";
  const CliRun r = grasp::testing::run_grasp(s, "train " + cfg.string() + " --print-config");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("angle_width_on_grasps: true"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("target_width_scale: 150"), std::string::npos) << r.out;
}

TEST(TrainCli, BadConfigsFailWithOneLineNamingFileLineAndKey) {
  const Scratch s("train_bad");
  struct Case {
    std::string yaml, set, expect;
  };
  const Case cases[] = {
      {"data:\n  root: x\ntrain:\n  epoch: 3\n", "", "cfg.yaml:4: unknown key 'train.epoch'"},
      {"data:\n  root: x\ntrian:\n  epochs: 3\n", "", "cfg.yaml:3: unknown section 'trian'"},
      {"data:\n  root: x\ntrain:\n  epochs: many\n", "", "cfg.yaml:4: key 'train.epochs': expected an integer, got 'many'"},
      {"data:\n  root: x\n", "--set optim.lr=-1", "key 'optim.lr': expected a positive number"},
      {"data:\n  root: x\n", "--set epochs=3", "--set 'epochs=3': expected a section.key name"},
      {"data: [1, 2\n", "", "cfg.yaml:"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.yaml + " " + c.set);
    const fs::path cfg = write_file(s, "cfg.yaml", c.yaml);
    const CliRun r = grasp::testing::run_grasp(s, "train " + cfg.string() + " " + c.set + " --print-config");
    EXPECT_EQ(r.code, 2);  // bad input
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
    EXPECT_EQ(lines(r.err), 1) << r.err;
    EXPECT_TRUE(r.out.empty()) << r.out;
  }
  const CliRun missing = grasp::testing::run_grasp(s, "train " + (s.dir / "nope.yaml").string());
  EXPECT_EQ(missing.code, 2);
  EXPECT_NE(missing.err.find("nope.yaml: cannot open configuration file"), std::string::npos) << missing.err;
}

TEST(TrainCli, ProgressBarOnATerminalOnlyAndNotWithQuiet) {
  const Scratch s("train_progress");
  const fs::path cfg = tiny_synthetic_config(s, 4, "", "epochs: 2, steps_per_epoch: 3");
  const std::string train = std::string(GRASP_BINARY) + " train " + cfg.string() + " --out ";
  // On a terminal (util-linux `script` gives the command a pseudo-terminal): one line redrawn per step.
  const CliRun tty = grasp::testing::run_command(s, "script -qec \"" + train + (s.dir / "a").string() + "\" /dev/null");
  ASSERT_EQ(tty.code, 0) << tty.out << tty.err;
  for (const char* part : {"\r  epoch 1/2 [########", "] 3/3 loss ", " img/s ETA 0:00, run <= ", "\r  epoch 2/2 ["})
    EXPECT_NE(tty.out.find(part), std::string::npos) << "'" << part << "' not in\n" << tty.out;
  EXPECT_NE(tty.out.find("epoch 2/2: loss "), std::string::npos) << tty.out;  // the per-epoch summary stays
  // --quiet on a terminal, and any run whose stderr is a file or a pipe: the summaries only.
  const CliRun quiet =
      grasp::testing::run_command(s, "script -qec \"" + train + (s.dir / "b").string() + " --quiet\" /dev/null");
  const CliRun logged = grasp::testing::run_command(s, train + (s.dir / "c").string());
  for (const CliRun* r : {&quiet, &logged}) {
    ASSERT_EQ(r->code, 0) << r->out << r->err;
    const std::string all = r->out + r->err;
    EXPECT_EQ(all.find("ETA"), std::string::npos) << all;
    EXPECT_NE(all.find("epoch 2/2: loss "), std::string::npos) << all;
  }
}

TEST(TrainCli, SelectingOnTheTestSplitIsTheReferenceProtocolAndSaysSo) {
  const Scratch s("train_select_on_test");
  const fs::path cfg = tiny_synthetic_config(s, 6, ", split: 'seq:0.5', val_fraction: 0.34", "epochs: 1, steps_per_epoch: 1");
  auto ids_after = [](const std::string& text, const std::string& tag) {  // "train X" / "test X" lines
    std::vector<std::string> ids;
    std::istringstream in(text);
    for (std::string line; std::getline(in, line);)
      if (line.rfind(tag + " ", 0) == 0) ids.push_back(line.substr(tag.size() + 1));
    return ids;
  };
  auto val_ids = [](const fs::path& run) {
    std::vector<std::string> ids;
    std::istringstream in(grasp::testing::slurp(run / "val_ids.txt"));
    for (std::string line; std::getline(in, line);)
      if (!line.empty() && line[0] != '#') ids.push_back(line);
    return ids;
  };

  // Honest (the default): validation images come out of the training half, and the table says so.
  const fs::path honest = s.dir / "honest";
  const CliRun h = grasp::testing::run_grasp(s, "train " + cfg.string() + " --quiet --out " + honest.string());
  ASSERT_EQ(h.code, 0) << h.err;
  const std::string split = grasp::testing::slurp(honest / "split.txt");
  const auto test_ids = ids_after(split, "test");
  ASSERT_EQ(test_ids.size(), 3u) << split;
  for (const auto& v : val_ids(honest))
    EXPECT_EQ(std::find(test_ids.begin(), test_ids.end(), v), test_ids.end()) << v << " is a test image";
  EXPECT_NE(h.out.find("best (selected on val)"), std::string::npos) << h.out;

  // train.select_on=test: the test images are the validation images, and every output says so.
  const fs::path ref = s.dir / "reference";
  const CliRun r = grasp::testing::run_grasp(
      s, "train " + cfg.string() + " --quiet --set train.select_on=test --out " + ref.string());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_EQ(val_ids(ref), test_ids);
  EXPECT_EQ(ids_after(grasp::testing::slurp(ref / "split.txt"), "train").size(), 3u) << "all of the training half trains";
  EXPECT_NE(grasp::testing::slurp(ref / "val_ids.txt").find("the TEST split: reference protocol"), std::string::npos);
  for (const std::string& text : {r.out, grasp::testing::slurp(ref / "test_eval.md")})
    EXPECT_NE(text.find("best (selected on TEST: reference protocol)"), std::string::npos) << text;
  EXPECT_NE(grasp::testing::slurp(ref / "train.log").find("validation = TEST split (reference protocol)"),
            std::string::npos);
}

// What makes a run's numbers mean less than they seem is said once, at its start (stderr and
// train.log), and never again on resume; resuming a run that was trained and tested does nothing.
TEST(TrainCli, WarningsOnceResumeSaysWhereAndAFinishedRunIsLeftAsItIs) {
  const Scratch s("train_warnings");
  const fs::path cfg = tiny_synthetic_config(s, 12, ", split: all, val_fraction: 0.2",
                                             "epochs: 2, steps_per_epoch: 2");
  const fs::path run = s.dir / "run";
  const CliRun first = grasp::testing::run_grasp(s, "train " + cfg.string() + " --out " + run.string() + " --quiet --set train.epochs=1");
  ASSERT_EQ(first.code, 0) << first.err;
  auto count = [](const std::string& text, const std::string& what) {
    size_t n = 0;
    for (size_t at = 0; (at = text.find(what, at)) != std::string::npos; at += what.size()) ++n;
    return n;
  };
  const std::string test_is_train = "data.split 'all' tests on the training images: the test score is not held out";
  const std::string tiny_val = "3 validation image(s) choose the best epoch: its accuracy moves in steps of 33 %";
  for (const auto& w : {test_is_train, tiny_val}) {
    EXPECT_EQ(count(first.err, "train: warning: " + w), 1u) << first.err;
    EXPECT_EQ(count(grasp::testing::slurp(run / "train.log"), "warning: " + w), 1u);
  }
  // Extended to 2 epochs: where it starts, no warning again.
  const CliRun more = grasp::testing::run_grasp(s, "train --resume " + run.string() + " --quiet --set train.epochs=2");
  ASSERT_EQ(more.code, 0) << more.err;
  EXPECT_NE(more.err.find("train: resumed at epoch 2, batch 0 (step 2) from " + (run / "checkpoints/last.safetensors").string()),
            std::string::npos) << more.err;
  EXPECT_EQ(count(more.err, "warning: "), 0u) << more.err;
  EXPECT_EQ(count(grasp::testing::slurp(run / "train.log"), "warning: "), 2u);
  // Finished and tested: nothing to do, nothing written.
  const std::string log = grasp::testing::slurp(run / "train.log"), metrics = grasp::testing::slurp(run / "metrics.csv");
  const auto eval_time = fs::last_write_time(run / "test_eval.json");
  const CliRun again = grasp::testing::run_grasp(s, "train --resume " + run.string() + " --quiet");
  EXPECT_EQ(again.code, 0) << again.err;
  EXPECT_EQ(again.err, "train: " + run.string() + " already finished (2 epochs, tested: test_eval.json); nothing to do\n");
  EXPECT_EQ(grasp::testing::slurp(run / "train.log"), log);
  EXPECT_EQ(grasp::testing::slurp(run / "metrics.csv"), metrics);
  EXPECT_EQ(fs::last_write_time(run / "test_eval.json"), eval_time);
}

// issue 36: the same config and seed give the same run on 1 and on 2 threads: every tensor of the
// last checkpoint (weights, batch-norm statistics, Adam moments) bit for bit, and every loss and
// validation figure of metrics.csv (its speed columns aside). GI-NNet at channel size 16 trains its
// convolutions through the GEMM and direct kernels both.
TEST(TrainCli, TheSameConfigAndSeedGiveTheSameRunOnAnyThreadCount) {
  const Scratch s("train_threads");
  const fs::path cfg = tiny_synthetic_config(s, 8, "", "epochs: 2, steps_per_epoch: 3");
  std::vector<std::string> metrics;
  std::vector<grasp::SafeTensorsFile> last;
  for (int threads : {1, 2}) {
    const fs::path run = s.dir / ("t" + std::to_string(threads));
    const CliRun r = grasp::testing::run_grasp(s, "train " + cfg.string() + " --set model.channel_size=16 --set data.output_size=64" +
                                                      " --set train.threads=" + std::to_string(threads) + " --quiet --out " +
                                                      run.string());
    ASSERT_EQ(r.code, 0) << r.err;
    std::string kept;
    std::istringstream in(grasp::testing::slurp(run / "metrics.csv"));
    std::vector<bool> clock;  // images_per_s, seconds: the columns of the wall clock
    for (std::string line; std::getline(in, line);) {
      std::vector<std::string> cols;
      std::stringstream cells(line);
      for (std::string c; std::getline(cells, c, ',');) cols.push_back(c);
      if (clock.empty())
        for (const auto& c : cols) clock.push_back(c == "images_per_s" || c == "seconds");
      ASSERT_EQ(cols.size(), clock.size()) << line;
      for (size_t i = 0; i < cols.size(); ++i)
        if (!clock[i]) kept += cols[i] + ",";
      kept += "\n";
    }
    EXPECT_EQ(std::count(clock.begin(), clock.end(), true), 2) << "metrics.csv lost its clock columns";
    metrics.push_back(kept);
    last.push_back(grasp::read_safetensors(run / "checkpoints/last.safetensors"));
  }
  EXPECT_EQ(metrics[0], metrics[1]);
  ASSERT_EQ(last[0].tensors.size(), last[1].tensors.size());
  for (const auto& [name, t] : last[0].tensors) EXPECT_EQ(t.bytes, last[1].at(name).bytes) << name;
}

// A run's config.yaml copied elsewhere: --print-config-for DIR writes its paths as a file in DIR must
// say them, and that copy loads back to the same configuration.
TEST(TrainCli, PrintConfigForAFolderRebasesThePathsToIt) {
  const Scratch s("train_print_for");
  fs::create_directories(s.dir / "data");
  fs::create_directories(s.dir / "models");
  const fs::path cfg = write_file(s, "cfg.yaml", "model: {arch: rginnet, input_channels: 3, vqvae_checkpoint: vq.safetensors}\n"
                                                 "data: {root: data}\n");
  // From the folder, with relative names, as the script runs it from the repository (absolute paths stay absolute).
  const std::string here = "cd " + s.dir.string() + " && " + GRASP_BINARY;
  const CliRun r = grasp::testing::run_command(s, here + " train cfg.yaml --print-config-for models");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("root: ../data"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("vqvae_checkpoint: ../vq.safetensors"), std::string::npos) << r.out;
  const fs::path copy = s.dir / "models" / "copy_config.yaml";
  std::ofstream(copy) << r.out;
  ASSERT_TRUE(fs::exists(cfg));
  const CliRun a = grasp::testing::run_command(s, here + " train cfg.yaml --print-config");
  const CliRun b = grasp::testing::run_command(s, here + " train models/copy_config.yaml --print-config");
  ASSERT_EQ(b.code, 0) << b.err;
  EXPECT_EQ(a.out, b.out);
}
