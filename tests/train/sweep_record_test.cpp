// The committed 5-fold split-ratio sweep (docs/results/cornell75_sweep) is what it claims: each fold's
// VQ-VAE pretrained on that fold's training side only; every cell trained by the committed recipe with
// only its fold, method, labels and seed changed, on exactly the labelled images train:F:S names (the
// semi-supervised methods also on unlabelled images of the fold's training side),
// evaluated on exactly its fold's test images (the folds' test images partition the 75); and
// sweep.csv / sweep.md / verdict.md what `grasp sweep-report` computes from the cells.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "data/cornell.h"
#include "data/split.h"
#include "eval/sweep_report.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"

using namespace grasp;
using grasp::testing::Scratch;
using grasp::testing::slurp;
namespace fs = std::filesystem;

namespace {

const char* kRecord = "docs/results/cornell75_sweep";
constexpr int kFolds = 5;

std::string fold_split(int k) { return "fold:" + std::to_string(k) + "/" + std::to_string(kFolds) + ":1"; }

std::set<std::string> id_set(const std::vector<std::string>& ids, const std::vector<size_t>& indices) {
  std::set<std::string> out;
  for (size_t i : indices) out.insert(ids.at(i));
  return out;
}

// The `KIND ID` lines of a split.txt (KIND: train, test or labelled), or the id lines of val_ids.txt.
std::set<std::string> lines_of(const fs::path& file, const std::string& kind) {
  std::stringstream in(slurp(file));
  std::set<std::string> out;
  for (std::string line; std::getline(in, line);) {
    if (line.empty() || line[0] == '#') continue;
    if (kind.empty()) out.insert(line);
    else if (line.rfind(kind + " ", 0) == 0) out.insert(line.substr(kind.size() + 1));
  }
  return out;
}

// The sets scripts/sweep_splits.sh gives cell (fold, fraction, method, seed) of the record.
std::vector<std::string> cell_sets(int fold, const std::string& fraction, const std::string& method, int seed) {
  std::vector<std::string> s;
  if (method == "rginnet")
    s.insert(s.end(), {"model.arch=rginnet", "model.input_channels=3",
                       "model.vqvae_checkpoint=" + (fs::path(GRASP_SOURCE_DIR) / kRecord / ("vqvae/k" + std::to_string(fold)) /
                                                     "checkpoints/best.safetensors").string()});
  if (method == "ginnet_rgb") s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=3"});
  if (method == "ginnet_rgbd") s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=4"});
  if (method == "mean_teacher")
    s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=4", "train.objective=mean_teacher"});
  if (method == "self_training")
    s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=4", "train.objective=self_training",
                       "semi.teacher_checkpoint=" + (fs::path(GRASP_SOURCE_DIR) / kRecord / "cells" /
                                                     ("k" + std::to_string(fold) + "_f" + fraction + "_ginnet_rgbd_s" +
                                                      std::to_string(seed)) / "checkpoints/best.safetensors").string()});
  if (method == "synth_pretrain")
    s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=4",
                       "model.init_checkpoint=" + (fs::path(GRASP_SOURCE_DIR) / kRecord / "synth/pretrain/weights.safetensors").string()});
  s.insert(s.end(), {"data.split=" + fold_split(fold), "data.labels=train:" + fraction + ":" + std::to_string(seed),
                     "train.seed=" + std::to_string(seed), "data.val_fraction=0", "train.early_stopping_patience=0",
                     "train.threads=1"});
  return s;
}

// A config's YAML with train.threads dropped (the script compares recipes without it too).
std::string recipe_yaml(const train::TrainConfig& c) {
  train::TrainConfig x = c;
  x.train.threads = 0;
  return train::to_yaml(x);
}

}  // namespace

TEST(SweepRecord, EachFoldsVqvaeSawOnlyThatFoldsTrainingSide) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR, record = source / kRecord;
  EXPECT_EQ(slurp(record / "sweep_protocol.txt"), "protocol honest, 5 folds (split seed 1)\n");
  int vqvaes = 0;
  for (int k = 1; k <= kFolds; ++k) {
    const fs::path vq = record / "vqvae" / ("k" + std::to_string(k));
    if (!fs::exists(vq / "test_eval.json")) continue;
    SCOPED_TRACE(vq.string());
    ++vqvaes;
    const data::Split split = data::make_split(ids, fold_split(k));
    const train::TrainConfig trained = train::load_config(vq / "config.yaml");
    const train::TrainConfig recipe = train::load_config(
        source / "configs/vqvae_cornell.yaml",
        {"data.root=" + root.string(), "data.split=" + fold_split(k), "data.dataset=cornell"});
    EXPECT_EQ(recipe_yaml(trained), recipe_yaml(recipe));
    std::set<std::string> seen = lines_of(vq / "split.txt", "train");
    for (const auto& id : lines_of(vq / "val_ids.txt", "")) EXPECT_TRUE(seen.insert(id).second) << id;
    EXPECT_EQ(seen, id_set(ids, split.train));
    EXPECT_EQ(lines_of(vq / "split.txt", "test"), id_set(ids, split.test));
    EXPECT_EQ(slurp(vq / "train.log").find("reference protocol"), std::string::npos);
    EXPECT_TRUE(fs::exists(vq / "checkpoints/best.safetensors")) << "every RGI-NNet cell of the fold reads it";
  }
  EXPECT_GE(vqvaes, 1);
}

// The synth_pretrain cells' pretraining: the committed recipe on the sweep's synthetic scenes (no
// real image), its weights kept without optimizer state.
TEST(SweepRecord, TheSyntheticPretrainingIsTheRecipeOnSyntheticScenes) {
  const fs::path source = GRASP_SOURCE_DIR, record = source / kRecord, run = record / "synth/pretrain";
  if (!fs::exists(run / "test_eval.json")) GTEST_SKIP() << "no synthetic pretraining in the record";
  const train::TrainConfig trained = train::load_config(run / "config.yaml");
  const train::TrainConfig recipe = train::load_config(source / "configs/synth_pretrain_cornell.yaml",
                                                       {"data.root=" + (record / "synth/data").string()});
  EXPECT_EQ(recipe_yaml(trained), recipe_yaml(recipe));
  EXPECT_EQ(trained.data.dataset, "synthetic");
  ASSERT_TRUE(fs::exists(run / "weights.safetensors"));
  EXPECT_LT(fs::file_size(run / "weights.safetensors"), 3u << 20) << "592,300 fp32 weights, no optimizer state";
}

TEST(SweepRecord, EveryCellFollowsTheRecipeOnItsLabelledImagesAndTheReportIsRecomputed) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR, record = source / kRecord;
  // The folds' test sides partition the images: each is tested exactly once per (method, fraction, seed).
  std::set<std::string> all_test;
  size_t test_total = 0;
  for (int k = 1; k <= kFolds; ++k) {
    const auto t = id_set(ids, data::make_split(ids, fold_split(k)).test);
    test_total += t.size();
    all_test.insert(t.begin(), t.end());
  }
  EXPECT_EQ(test_total, ids.size());
  EXPECT_EQ(all_test.size(), ids.size());

  const std::regex name_re(R"(k([1-9])_f([0-9.]+)_(rginnet|ginnet_rgb|ginnet_rgbd|mean_teacher|self_training|synth_pretrain)_s([0-9]+))");
  int cells = 0;
  Scratch tmp("sweep_record");
  ASSERT_TRUE(fs::exists(record / "cells"));
  for (const auto& e : fs::directory_iterator(record / "cells")) {
    SCOPED_TRACE(e.path().string());
    const std::string name = e.path().filename().string();
    std::smatch m;
    ASSERT_TRUE(std::regex_match(name, m, name_re)) << name;
    if (!fs::exists(e.path() / "test_eval.json")) continue;  // still training (only finished cells are committed)
    ++cells;
    const int fold = std::stoi(m[1]), seed = std::stoi(m[4]);
    const std::string fraction = m[2];
    const data::Split split = data::make_split(ids, fold_split(fold));
    const train::TrainConfig trained = train::load_config(e.path() / "config.yaml");
    const train::TrainConfig recipe =
        train::load_config(source / "configs/rginnet_cornell.yaml", cell_sets(fold, fraction, m[3], seed));
    EXPECT_EQ(train::to_yaml(trained), train::to_yaml(recipe));
    const auto labelled = data::select_labelled(ids, split.train, "train:" + fraction + ":" + std::to_string(seed));
    EXPECT_EQ(lines_of(e.path() / "split.txt", "labelled"), id_set(ids, labelled));
    const std::set<std::string> trained_on = lines_of(e.path() / "split.txt", "train");
    if (m[3] == "mean_teacher" || m[3] == "self_training") {
      // Trained on the labelled images and unlabelled ones of the fold's training side (self-training:
      // those the teacher pseudo-labelled, as many as its log says).
      const std::set<std::string> side = id_set(ids, split.train), have = id_set(ids, labelled);
      EXPECT_TRUE(std::includes(side.begin(), side.end(), trained_on.begin(), trained_on.end()));
      EXPECT_TRUE(std::includes(trained_on.begin(), trained_on.end(), have.begin(), have.end()));
      std::smatch pl;
      const std::string log = slurp(e.path() / "train.log");
      if (m[3] == "self_training") {
        ASSERT_TRUE(std::regex_search(log, pl, std::regex(R"(self-training: ([0-9]+) of [0-9]+ unlabelled images pseudo-labelled)")));
        EXPECT_EQ(trained_on.size(), have.size() + std::stoul(pl[1]));
      }
    } else {
      EXPECT_EQ(trained_on, id_set(ids, labelled));
    }
    const nlohmann::json eval = nlohmann::json::parse(slurp(e.path() / "test_eval.json"));
    std::set<std::string> evaluated;
    int successes = 0;
    for (const auto& image : eval["per_image"]) {
      evaluated.insert(image["id"].get<std::string>());
      successes += image["success"].get<bool>() ? 1 : 0;
    }
    EXPECT_EQ(evaluated, id_set(ids, split.test));
    EXPECT_EQ(eval["correct"].get<int>(), successes);
    EXPECT_NE(slurp(e.path() / "test_eval.md").find("last epoch (no validation images)"), std::string::npos);
    const fs::path to = tmp.dir / "cells" / name;
    fs::create_directories(to);
    for (const char* f : {"test_eval.json", "metrics.csv", "split.txt", "config.yaml", "train.log", "wall.txt"})
      if (fs::exists(e.path() / f)) fs::copy_file(e.path() / f, to / f);
  }
  ASSERT_GT(cells, 0);
  // The report: what grasp sweep-report writes from exactly these cells (and the pretrainings' minutes).
  fs::copy(record / "sweep_protocol.txt", tmp.dir / "sweep_protocol.txt");
  for (int k = 1; k <= kFolds; ++k) {
    const fs::path vq = record / "vqvae" / ("k" + std::to_string(k));
    if (!fs::exists(vq / "test_eval.json")) continue;  // still training (not committed)
    fs::create_directories(tmp.dir / "vqvae" / vq.filename());
    for (const char* f : {"metrics.csv", "wall.txt", "test_eval.json"})
      if (fs::exists(vq / f)) fs::copy_file(vq / f, tmp.dir / "vqvae" / vq.filename() / f);
  }
  if (const fs::path synth = record / "synth/pretrain"; fs::exists(synth / "test_eval.json")) {
    fs::create_directories(tmp.dir / "synth/pretrain");
    for (const char* f : {"metrics.csv", "wall.txt", "test_eval.json"})
      if (fs::exists(synth / f)) fs::copy_file(synth / f, tmp.dir / "synth/pretrain" / f);
  }
  eval::write_sweep_report(eval::read_sweep(tmp.dir), tmp.dir);
  const std::string csv = slurp(record / "sweep.csv");
  EXPECT_EQ(csv, slurp(tmp.dir / "sweep.csv"));
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), cells + 1) << "a row per committed cell";
  auto body = [](const std::string& md) { return md.substr(md.find('\n')); };  // the title names the folder
  EXPECT_EQ(body(slurp(record / "sweep.md")), body(slurp(tmp.dir / "sweep.md")));
  EXPECT_EQ(slurp(record / "verdict.md"), slurp(tmp.dir / "verdict.md"));
}
