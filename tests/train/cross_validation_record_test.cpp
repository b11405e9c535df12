// The committed cross-validation record (docs/results/cv5, issue 6) is what it claims to be: each
// fold trained by the committed recipe on its own split, evaluated on exactly its held-out images.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <string>

#include "data/cornell.h"
#include "data/split.h"
#include "support/shared.h"
#include "train/config.h"

using namespace grasp;
namespace fs = std::filesystem;

namespace {

// The ids of `indices` in `ids`, as a set.
std::set<std::string> id_set(const std::vector<std::string>& ids, const std::vector<size_t>& indices) {
  std::set<std::string> out;
  for (size_t i : indices) out.insert(ids.at(i));
  return out;
}

// The non-comment lines of a val_ids.txt.
std::set<std::string> read_ids(const fs::path& file) {
  std::ifstream in(file);
  std::set<std::string> out;
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#') out.insert(line);
  return out;
}

}  // namespace

TEST(CrossValidationRecord, EachFoldFollowsTheRecipeAndIsEvaluatedOnItsOwnHeldOutImages) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR;
  const fs::path record = source / "docs/results/cv5";
  constexpr int kFolds = 5;
  std::set<std::string> held_out_so_far;
  int folds_found = 0;
  for (int k = 1; k <= kFolds; ++k) {
    const fs::path fold = record / ("fold" + std::to_string(k));
    if (!fs::exists(fold)) continue;
    SCOPED_TRACE(fold.string());
    ++folds_found;
    const std::string spec = "fold:" + std::to_string(k) + "/" + std::to_string(kFolds) + ":1";

    // Trained by the committed recipe, with only the split changed.
    const train::TrainConfig trained = train::load_config(fold / "config.yaml");
    const train::TrainConfig recipe = train::load_config(source / "configs/ginnet_cornell75.yaml", {"data.split=" + spec});
    EXPECT_EQ(train::to_yaml(trained), train::to_yaml(recipe));

    // Its split file is the spec's split; validation images came from the training side only.
    const data::Split expected = data::make_split(ids, spec);
    const data::Split written = data::make_split(ids, "ids:" + (fold / "split.txt").string());
    EXPECT_EQ(id_set(ids, written.test), id_set(ids, expected.test));
    std::set<std::string> train_and_val = id_set(ids, written.train);
    const std::set<std::string> val = read_ids(fold / "val_ids.txt");
    EXPECT_FALSE(val.empty());
    for (const auto& id : val) EXPECT_TRUE(train_and_val.insert(id).second) << id << " both trains and validates";
    EXPECT_EQ(train_and_val, id_set(ids, expected.train));

    // The held-out evaluation covers exactly the fold's test images, and its count adds up.
    std::ifstream in(fold / "test_eval.json");
    const nlohmann::json eval = nlohmann::json::parse(in);
    EXPECT_EQ(eval["split"], spec);
    std::set<std::string> evaluated;
    int successes = 0;
    for (const auto& image : eval["per_image"]) {
      evaluated.insert(image["id"].get<std::string>());
      successes += image["success"].get<bool>() ? 1 : 0;
    }
    EXPECT_EQ(evaluated, id_set(ids, expected.test));
    EXPECT_EQ(eval["images"].get<int>(), int(expected.test.size()));
    EXPECT_EQ(eval["correct"].get<int>(), successes);

    // Folds hold out disjoint images.
    for (const auto& id : evaluated) EXPECT_TRUE(held_out_so_far.insert(id).second) << id << " held out twice";
  }
  EXPECT_GE(folds_found, 1) << "no fold under " << record;
  if (folds_found == kFolds) EXPECT_EQ(held_out_so_far.size(), ids.size());
}
