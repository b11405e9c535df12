// scripts/sweep_splits.sh over folds and label draws, in both protocols, on tiny synthetic scenes:
// every image tested once per (method, fraction, seed), a second run trains nothing, the paper
// protocol's rows marked and kept apart, and each bad input one line naming the fix.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "support/cli_run.h"
#include "support/tiny_sweep.h"

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;
using grasp::testing::run_command;
using grasp::testing::run_grasp;
using grasp::testing::Scratch;
using grasp::testing::slurp;

const std::vector<std::string> kMethods = {"rginnet", "ginnet_rgb", "ginnet_rgbd"};

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = 0; (at = text.find(what, at)) != std::string::npos; at += what.size()) ++n;
  return n;
}

// The lines of `text`, without the empty last one.
std::vector<std::string> lines(const std::string& text) {
  std::vector<std::string> out;
  std::stringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

struct Space {
  Scratch s;
  fs::path data, vq_cfg, cell_cfg, synth_cfg;
  std::set<std::string> ids;
  explicit Space(const std::string& tag) : s(tag) {
    data = s.dir / "data";
    EXPECT_EQ(run_grasp(s, "synth --out " + data.string() + " --n 12 --seed 5").code, 0);
    vq_cfg = s.dir / "vqvae.yaml";
    cell_cfg = s.dir / "cell.yaml";
    std::ofstream(vq_cfg) << grasp::testing::with_data(grasp::testing::kTinySweepVqvae, data.string());
    std::ofstream(cell_cfg) << grasp::testing::with_data(grasp::testing::kTinySweepCell, data.string());
    synth_cfg = s.dir / "synth.yaml";
    std::ofstream(synth_cfg) << grasp::testing::with_data(grasp::testing::kTinySweepSynth, "set-by-the-sweep");
    const CliRun list = run_grasp(s, "data-info --data " + data.string() + " --dataset synthetic --list");
    for (const auto& l : lines(list.out))
      if (std::regex_match(l, std::regex(R"(\S+ [0-9]+ (train\+test|train|test|-).*)"))) ids.insert(l.substr(0, l.find(' ')));
  }
  CliRun sweep(const fs::path& out, const std::string& options, const std::string& env = "") const {
    return run_command(s, env + " GRASP=" + std::string(GRASP_BINARY) + " bash " + GRASP_SOURCE_DIR + "/scripts/sweep_splits.sh " +
                              cell_cfg.string() + " " + out.string() + " --vqvae-config " + vq_cfg.string() +
                              " --synth-config " + synth_cfg.string() + " " + options);
  }
};

// test image id -> how many times it was tested, over the folds of (fraction, method, seed).
std::map<std::string, int> tested(const fs::path& out, int folds, const std::string& f, const std::string& m, int seed) {
  std::map<std::string, int> n;
  for (int k = 1; k <= folds; ++k) {
    const fs::path cell = out / "cells" / ("k" + std::to_string(k) + "_f" + f + "_" + m + "_s" + std::to_string(seed));
    const auto j = nlohmann::json::parse(slurp(cell / "test_eval.json"));
    for (const auto& img : j.at("per_image")) ++n[img.at("id").get<std::string>()];
  }
  return n;
}

std::string labelled_of(const fs::path& cell) {
  std::string out;
  for (const auto& l : lines(slurp(cell / "split.txt")))
    if (l.rfind("labelled ", 0) == 0) out += l + "\n";
  return out;
}

}  // namespace

TEST(SweepFolds, EveryImageTestedOncePerMethodFractionAndSeedAndASecondRunTrainsNothing) {
  const Space w("sweep_folds");
  ASSERT_EQ(w.ids.size(), 12u);
  const fs::path out = w.s.dir / "honest";
  const CliRun first = w.sweep(out, "--folds 2 --seeds 2 --fractions 0.5,1 --jobs 2");
  ASSERT_EQ(first.code, 0) << first.out << first.err;
  // The plan first, then a progress line after each cell.
  EXPECT_NE(first.out.find("sweep_splits: 24 planned, 0 finished, 24 to train: about "), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("sweep_splits: [24/24] "), std::string::npos) << first.out;
  for (const std::string f : {"0.5", "1"})
    for (const auto& m : kMethods)
      for (int seed : {1, 2}) {
        SCOPED_TRACE(f + " " + m + " seed " + std::to_string(seed));
        const auto n = tested(out, 2, f, m, seed);
        std::set<std::string> seen;
        for (const auto& [id, times] : n) {
          EXPECT_EQ(times, 1) << id;
          seen.insert(id);
        }
        EXPECT_EQ(seen, w.ids);
      }
  // The same labelled images for every method of a (fold, fraction, seed); another seed draws others.
  for (int k : {1, 2}) {
    const std::string base = "k" + std::to_string(k) + "_f0.5_";
    const std::string ref = labelled_of(out / "cells" / (base + "rginnet_s1"));
    EXPECT_FALSE(ref.empty());
    for (const auto& m : kMethods) EXPECT_EQ(labelled_of(out / "cells" / (base + m + "_s1")), ref) << m;
    EXPECT_NE(labelled_of(out / "cells" / (base + "rginnet_s2")), ref) << "seed 2 draws its own labelled images";
  }
  // One VQ-VAE per fold, on that fold's training side only.
  for (int k : {1, 2}) {
    const std::string split = slurp(out / "vqvae" / ("k" + std::to_string(k)) / "split.txt");
    EXPECT_NE(split.find("fold:" + std::to_string(k) + "/2:1"), std::string::npos) << split;
  }
  EXPECT_FALSE(fs::exists(out / "vqvae/all"));
  const std::string csv = slurp(out / "sweep.csv");
  EXPECT_EQ(lines(csv).front(), "protocol,fold,fraction,labelled_images,method,seed,test_correct,test_images,accuracy,"
                                "best_epoch,training_minutes");
  EXPECT_EQ(lines(csv).size(), 25u);
  EXPECT_EQ(count(csv, "\nhonest,"), 24u);
  const std::string md = slurp(out / "sweep.md");
  EXPECT_EQ(lines(md).front().find("honest protocol"), lines(md).front().size() - 15) << lines(md).front();
  EXPECT_NE(md.find("| 0.5 | 3.0 | RGI-NNet | 4 | "), std::string::npos) << "4 runs (2 folds x 2 seeds) pooled\n" << md;
  EXPECT_NE(md.find("McNemar"), std::string::npos);
  EXPECT_TRUE(fs::exists(out / "sweep.png"));
  EXPECT_TRUE(fs::exists(out / "verdict.md"));

  // Again: nothing trains (no cell's log grows), the report is the same.
  std::map<std::string, std::string> logs;
  for (const auto& e : fs::directory_iterator(out / "cells")) logs[e.path().string()] = slurp(e.path() / "train.log");
  const CliRun again = w.sweep(out, "--folds 2 --seeds 2 --fractions 0.5,1 --jobs 2");
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_EQ(count(again.out, " already done\n"), 24u) << again.out;
  EXPECT_NE(again.out.find("24 planned, 24 finished, 0 to train"), std::string::npos) << again.out;
  for (const auto& [dir, log] : logs) EXPECT_EQ(slurp(fs::path(dir) / "train.log"), log) << dir;
  EXPECT_EQ(slurp(out / "sweep.csv"), csv);
}

TEST(SweepFolds, PaperProtocolIsMarkedAndNeverMixedWithHonestRows) {
  const Space w("sweep_paper");
  const fs::path honest = w.s.dir / "honest", paper = w.s.dir / "paper";
  const CliRun h = w.sweep(honest, "--folds 2 --fractions 1 --methods ginnet_rgb");
  ASSERT_EQ(h.code, 0) << h.out << h.err;
  const CliRun p = w.sweep(paper, "--folds 2 --seeds 2 --fractions 1 --protocol paper --jobs 2");
  ASSERT_EQ(p.code, 0) << p.out << p.err;
  for (const auto& m : kMethods)
    for (int seed : {1, 2}) {
      std::set<std::string> seen;
      for (const auto& [id, times] : tested(paper, 2, "1", m, seed)) {
        EXPECT_EQ(times, 1) << m << " seed " << seed << " " << id;
        seen.insert(id);
      }
      EXPECT_EQ(seen, w.ids) << m << " seed " << seed;
    }
  // One VQ-VAE for every fold, on every image (the test images too), labelled so.
  EXPECT_FALSE(fs::exists(paper / "vqvae/k1"));
  EXPECT_NE(slurp(paper / "vqvae/all/train.log").find("reference protocol"), std::string::npos);
  for (int k : {1, 2}) {
    const fs::path cell = paper / "cells" / ("k" + std::to_string(k) + "_f1_rginnet_s1");
    EXPECT_NE(slurp(cell / "test_eval.md").find("selected on TEST"), std::string::npos) << cell;
    EXPECT_NE(slurp(cell / "config.yaml").find("select_on: test"), std::string::npos) << cell;
  }
  const std::string md = slurp(paper / "sweep.md"), csv = slurp(paper / "sweep.csv");
  EXPECT_EQ(md.rfind("# PAPER PROTOCOL", 0), 0u) << md.substr(0, 200);
  EXPECT_EQ(count(csv, "\npaper,"), 12u) << csv;
  EXPECT_EQ(count(csv, "\nhonest,"), 0u) << csv;
  EXPECT_EQ(count(slurp(honest / "sweep.csv"), "\npaper,"), 0u);

  // The paper protocol into the honest OUT (or the reverse, or another fold count): one line, no training.
  const CliRun mixed = w.sweep(honest, "--folds 2 --fractions 1 --protocol paper");
  EXPECT_EQ(mixed.code, 1);
  EXPECT_EQ(mixed.err, "sweep_splits: " + honest.string() + " holds a sweep with protocol honest, 2 folds (split seed 1), "
                       "not protocol paper, 2 folds (split seed 1): use another OUT for it\n");
  EXPECT_FALSE(fs::exists(honest / "cells/k1_f1_rginnet_s1"));
  const CliRun folds = w.sweep(paper, "--folds 3 --fractions 1 --protocol paper");
  EXPECT_EQ(folds.code, 1);
  EXPECT_NE(folds.err.find("holds a sweep with protocol paper, 2 folds"), std::string::npos) << folds.err;
}

TEST(SweepFolds, BadInputsAreOneLineEach) {
  const Space w("sweep_bad");
  const fs::path out = w.s.dir / "out";
  auto one_line = [](const CliRun& r, const std::string& want) {
    EXPECT_EQ(r.code, 1) << r.out << r.err;
    EXPECT_EQ(count(r.err, "\n"), 1u) << r.err;
    EXPECT_NE(r.err.find(want), std::string::npos) << r.err;
  };
  one_line(w.sweep(out, "--folds 1"), "sweep_splits: --folds expects 2 to 12 (the images of " + w.data.string() +
                                          ": each one tested once), got 1");
  one_line(w.sweep(out, "--folds 13"), "--folds expects 2 to 12");
  one_line(w.sweep(out, "--folds 2 --fractions 0.1"),
           "sweep_splits: fraction 0.1 leaves no labelled image in fold 1/2 (floor(0.1 x 6 training images) = 0)");
  one_line(w.sweep(out, "--folds 2 --fractions 0"), "--fractions expects labelled fractions in (0, 1], got '0'");
  one_line(w.sweep(out, "--protocol leaky"), "--protocol expects honest or paper, got 'leaky'");
  one_line(w.sweep(out, "--folds 2 --cell k3_f1_ginnet_rgb_s1"), "cell 'k3_f1_ginnet_rgb_s1': fold 3 is not within 1..2");
  EXPECT_FALSE(fs::exists(out / "cells/k1_f0.1_rginnet_s1"));

  // A cell folder trained by another configuration is not skipped, resumed or overwritten.
  const CliRun ok = w.sweep(out, "--folds 2 --fractions 1 --methods ginnet_rgb");
  ASSERT_EQ(ok.code, 0) << ok.out << ok.err;
  const std::string log = slurp(out / "cells/k1_f1_ginnet_rgb_s1/train.log");
  one_line(w.sweep(out, "--folds 2 --fractions 1 --methods ginnet_rgb -- --set train.epochs=3"),
           "sweep_splits: " + out.string() + "/cells/k1_f1_ginnet_rgb_s1 was trained with another configuration "
           "(its config.yaml has 'epochs: 2'); use another output folder or remove " + out.string() +
           "/cells/k1_f1_ginnet_rgb_s1");
  EXPECT_EQ(slurp(out / "cells/k1_f1_ginnet_rgb_s1/train.log"), log);
}

TEST(SweepFolds, ReportTakesTheSweepOrItsCellsFolderAndSaysWhatItWrote) {
  const Space w("sweep_report_forms");
  const fs::path out = w.s.dir / "out", elsewhere = w.s.dir / "report";
  const CliRun ok = w.sweep(out, "--folds 2 --fractions 1 --methods ginnet_rgb,ginnet_rgbd --jobs 2");
  ASSERT_EQ(ok.code, 0) << ok.out << ok.err;
  const CliRun a = run_grasp(w.s, "sweep-report " + (out / "cells").string() + " --out " + elsewhere.string());
  ASSERT_EQ(a.code, 0) << a.err;
  for (const char* f : {"sweep.md", "sweep.csv", "verdict.md", "sweep.png"}) {
    EXPECT_TRUE(fs::exists(elsewhere / f)) << f;
    EXPECT_NE(a.err.find("sweep-report: wrote " + (elsewhere / f).string() + "\n"), std::string::npos) << a.err;
  }
  EXPECT_EQ(slurp(elsewhere / "sweep.csv"), slurp(out / "sweep.csv"));
  EXPECT_NE(slurp(elsewhere / "sweep.md").find("| 1 | 6.0 | GI-NNet RGB | 2 | "), std::string::npos)
      << "2 runs (folds) a point\n" << slurp(elsewhere / "sweep.md");
  // One run a point (fold 1's cells alone): no standard deviation to give.
  const fs::path one = w.s.dir / "one";
  fs::create_directories(one / "cells");
  for (const char* c : {"k1_f1_ginnet_rgb_s1", "k1_f1_ginnet_rgbd_s1"}) fs::copy(out / "cells" / c, one / "cells" / c);
  ASSERT_EQ(run_grasp(w.s, "sweep-report " + one.string()).code, 0);
  EXPECT_NE(slurp(one / "sweep.md").find("+- n/a |"), std::string::npos) << slurp(one / "sweep.md");
  // A folder under cells/ that is not a cell: the naming rule, not a missing file.
  fs::create_directories(out / "cells/f0.5_rginnet_s1");
  const CliRun bad = run_grasp(w.s, "sweep-report " + out.string());
  EXPECT_EQ(bad.code, 2);
  EXPECT_NE(bad.err.find("a cell folder is named kK_fF_METHOD_sS"), std::string::npos) << bad.err;
}

// The record keeps no checkpoints: on a fresh clone a self-training cell's teacher is trained again
// aside and must give the recorded test decisions before its weights are used; a record it does not
// reproduce stops the cell. The synth_pretrain cells share one pretraining on the sweep's own
// scenes, kept as weights without optimizer state.
TEST(SweepFolds, MissingTeacherIsTrainedAgainAndCheckedAndSyntheticPretrainingIsSharedByTheFolds) {
  const Space w("sweep_semi");
  const fs::path out = w.s.dir / "out";
  const std::string opts = "--folds 2 --fractions 1 --methods ginnet_rgbd,self_training,synth_pretrain --jobs 2"
                           " -- --set semi.confidence=0.05 --set semi.pseudo_min_distance=4";
  const std::string env = "SYNTH_SCENES=8";
  const CliRun first = w.sweep(out, opts, env);
  ASSERT_EQ(first.code, 0) << first.out << first.err;
  for (int k : {1, 2}) {
    const std::string cell = "k" + std::to_string(k) + "_f1_synth_pretrain_s1";
    EXPECT_NE(slurp(out / "cells" / cell / "config.yaml").find("init_checkpoint: " + (out / "synth/pretrain/weights.safetensors").string()),
              std::string::npos) << cell;
    EXPECT_TRUE(fs::exists(out / "cells" / cell / "test_eval.json")) << cell;
  }
  EXPECT_TRUE(fs::exists(out / "synth/pretrain/weights.safetensors"));
  EXPECT_LT(fs::file_size(out / "synth/pretrain/weights.safetensors"),
            fs::file_size(out / "synth/pretrain/checkpoints/best.safetensors")) << "weights without the optimizer state";
  EXPECT_EQ(count(slurp(out / "synth/pretrain/train.log"), "epoch 1:"), 1u) << "one pretraining for both folds";
  EXPECT_NE(slurp(out / "synth/pretrain/config.yaml").find("synth/data"), std::string::npos);
  EXPECT_NE(slurp(out / "sweep.md").find("Synthetic pretraining RGB-D"), std::string::npos) << slurp(out / "sweep.md");
  EXPECT_NE(slurp(out / "sweep.md").find(" in the VQ-VAE pretraining, 0.0 in the synthetic pretraining ("), std::string::npos)
      << "its compute counted";

  // A fresh clone: the teachers' checkpoints are gone, and so is a self-training cell.
  const fs::path teacher = out / "cells/k1_f1_ginnet_rgbd_s1";
  const std::string teacher_log = slurp(teacher / "train.log");
  fs::remove_all(teacher / "checkpoints");
  fs::remove_all(out / "cells/k1_f1_self_training_s1");
  const CliRun again = w.sweep(out, opts, env);
  ASSERT_EQ(again.code, 0) << again.out << again.err;
  EXPECT_NE(again.out.find("teacher k1_f1_ginnet_rgbd_s1 trained again: the recorded test decisions, weights restored"),
            std::string::npos) << again.out;
  EXPECT_TRUE(fs::exists(teacher / "checkpoints/best.safetensors"));
  EXPECT_EQ(slurp(teacher / "train.log"), teacher_log) << "the record itself is not rewritten";
  EXPECT_TRUE(fs::exists(out / "cells/k1_f1_self_training_s1/test_eval.json"));
  EXPECT_EQ(count(again.out, "synth: "), 0u) << "the scenes are made once\n" << again.out;

  // A record the retrained teacher does not reproduce: the cell stops, naming both files.
  const fs::path t2 = out / "cells/k2_f1_ginnet_rgbd_s1";
  auto eval = nlohmann::json::parse(slurp(t2 / "test_eval.json"));
  eval["per_image"][0]["success"] = !eval["per_image"][0]["success"].get<bool>();
  std::ofstream(t2 / "test_eval.json") << eval.dump();
  fs::remove_all(t2 / "checkpoints");
  fs::remove_all(out / "cells/k2_f1_self_training_s1");
  const CliRun wrong = w.sweep(out, "--folds 2 --cell k2_f1_self_training_s1 " + opts.substr(opts.find(" -- ")), env);
  EXPECT_NE(wrong.code, 0) << wrong.out;
  EXPECT_NE(wrong.err.find("the retrained teacher decides 1 of "), std::string::npos) << wrong.err;
  EXPECT_FALSE(fs::exists(t2 / "checkpoints/best.safetensors"));
  EXPECT_FALSE(fs::exists(out / "cells/k2_f1_self_training_s1/test_eval.json"));
}
