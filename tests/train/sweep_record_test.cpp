// The committed RGI-NNet split-ratio sweep record (docs/results/rginnet_sweep) is what it claims:
// the VQ-VAE pretrained on the training side of fold 1/5 only; every cell trained by the committed
// recipe with only its method, labels and seed changed, on exactly the labelled images train:F:S
// names, evaluated on exactly the 15 test images; sweep.csv and sweep.md recomputed from the cells.
#include <gtest/gtest.h>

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

const char* kTestSplit = "fold:1/5:1";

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

// The sets scripts/sweep_splits.sh gives a cell of (fraction, method, seed).
std::vector<std::string> cell_sets(const std::string& fraction, const std::string& method, int seed) {
  std::vector<std::string> s = {"data.root=../shared/data/cornell"};
  if (method == "rginnet")
    s.insert(s.end(), {"model.arch=rginnet", "model.input_channels=3",
                       "model.vqvae_checkpoint=runs/rginnet_sweep/vqvae/checkpoints/best.safetensors"});
  if (method == "ginnet_rgb") s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=3"});
  if (method == "ginnet_rgbd") s.insert(s.end(), {"model.arch=ginnet", "model.input_channels=4"});
  s.insert(s.end(), {"data.labels=train:" + fraction + ":" + std::to_string(seed), "train.seed=" + std::to_string(seed),
                     "data.val_fraction=0", "train.early_stopping_patience=0", "train.threads=1"});
  return s;
}

}  // namespace

TEST(SweepRecord, VqvaeSawOnlyTheTrainingSideOfTheTestSplit) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path vq = fs::path(GRASP_SOURCE_DIR) / "docs/results/rginnet_sweep/vqvae";
  const data::Split split = data::make_split(ids, kTestSplit);
  const train::TrainConfig trained = train::load_config(vq / "config.yaml");
  const train::TrainConfig recipe = train::load_config(
      fs::path(GRASP_SOURCE_DIR) / "configs/vqvae_cornell.yaml",
      {"data.root=../shared/data/cornell", std::string("data.split=") + kTestSplit, "data.dataset=cornell", "train.threads=2"});
  EXPECT_EQ(train::to_yaml(trained), train::to_yaml(recipe));
  std::set<std::string> seen = lines_of(vq / "split.txt", "train");
  for (const auto& id : lines_of(vq / "val_ids.txt", "")) EXPECT_TRUE(seen.insert(id).second) << id;
  EXPECT_EQ(seen, id_set(ids, split.train));
  EXPECT_EQ(lines_of(vq / "split.txt", "test"), id_set(ids, split.test));
  EXPECT_EQ(slurp(vq / "train.log").find("reference protocol"), std::string::npos);
}

TEST(SweepRecord, EveryCellFollowsTheRecipeOnItsLabelledImagesAndTheReportIsRecomputed) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR, record = source / "docs/results/rginnet_sweep";
  const data::Split split = data::make_split(ids, kTestSplit);
  const std::regex name_re(R"(f([0-9.]+)_(rginnet|ginnet_rgb|ginnet_rgbd)_s([0-9]+))");
  int cells = 0;
  if (fs::exists(record / "cells"))
    for (const auto& e : fs::directory_iterator(record / "cells")) {
      SCOPED_TRACE(e.path().string());
      const std::string name = e.path().filename().string();
      std::smatch m;
      ASSERT_TRUE(std::regex_match(name, m, name_re)) << name;
      if (!fs::exists(e.path() / "test_eval.json")) continue;  // unfinished: resumable checkpoint only
      ++cells;
      const std::string fraction = m[1];
      const int seed = std::stoi(m[3]);
      const train::TrainConfig trained = train::load_config(e.path() / "config.yaml");
      const train::TrainConfig recipe =
          train::load_config(source / "configs/rginnet_cornell.yaml", cell_sets(fraction, m[2], seed));
      EXPECT_EQ(train::to_yaml(trained), train::to_yaml(recipe));
      const auto labelled = data::select_labelled(ids, split.train, "train:" + fraction + ":" + std::to_string(seed));
      EXPECT_EQ(lines_of(e.path() / "split.txt", "labelled"), id_set(ids, labelled));
      EXPECT_EQ(lines_of(e.path() / "split.txt", "train"), id_set(ids, labelled));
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
    }
  // The issue's sweep is complete: 5 fractions x 3 methods, seed 1, every cell finished.
  EXPECT_EQ(cells, 15) << "finished cells in " << record;
  // sweep.csv / sweep.md: what grasp sweep-report writes from these cells, and every cell they list.
  if (cells == 0) {
    EXPECT_FALSE(fs::exists(record / "sweep.csv")) << "a report without finished cells";
    return;
  }
  Scratch tmp("sweep_record");
  for (const auto& e : fs::directory_iterator(record / "cells")) {
    if (!fs::exists(e.path() / "test_eval.json")) continue;
    const fs::path to = tmp.dir / "cells" / e.path().filename();
    fs::create_directories(to);
    for (const char* f : {"test_eval.json", "metrics.csv", "split.txt", "config.yaml", "train.log"})
      if (fs::exists(e.path() / f)) fs::copy_file(e.path() / f, to / f);
  }
  eval::write_sweep_report(tmp.dir, eval::read_sweep_cells(tmp.dir));
  EXPECT_EQ(slurp(record / "sweep.csv"), slurp(tmp.dir / "sweep.csv"));
  auto body = [](const std::string& md) { return md.substr(md.find('\n')); };  // the title names the folder
  EXPECT_EQ(body(slurp(record / "sweep.md")), body(slurp(tmp.dir / "sweep.md")));
}
