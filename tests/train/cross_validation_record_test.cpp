// The committed cross-validation records (docs/results/cv5 and cv5_reference_protocol) are what
// they claim: every fold the summary lists is present, trained by the committed recipe on its own
// split and evaluated on exactly its held-out images, and cv_summary.md and docs/measured.md's headline
// figures are recomputed here from the fold files.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "data/cornell.h"
#include "data/split.h"
#include "support/run_dir.h"
#include "support/shared.h"
#include "train/config.h"

using namespace grasp;
using grasp::testing::metrics_rows;
using grasp::testing::slurp;
namespace fs = std::filesystem;

namespace {

constexpr int kFolds = 5;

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

std::string format(const char* fmt, double a, double b = 0, double c = 0) {
  char buf[128];
  std::snprintf(buf, sizeof buf, fmt, a, b, c);
  return buf;
}

// One fold's figures, read from its own files.
struct Fold {
  int k = 0, images = 0, correct = 0, best_epoch = 0, epochs = 0;
  double minutes = 0;
};

Fold read_fold(const fs::path& dir, int k) {
  Fold f;
  f.k = k;
  const nlohmann::json eval = nlohmann::json::parse(slurp(dir / "test_eval.json"));
  f.images = eval["images"].get<int>();
  f.correct = eval["correct"].get<int>();
  // The last epoch train.log marks "best" (1-based, as cv_summary.md prints it).
  std::stringstream log(slurp(dir / "train.log"));
  const std::regex best_line(R"(^epoch ([0-9]+): .* best$)");
  for (std::string line; std::getline(log, line);) {
    std::smatch m;
    if (std::regex_match(line, m, best_line)) f.best_epoch = std::stoi(m[1]);
  }
  const auto rows = metrics_rows(dir);
  EXPECT_FALSE(rows.empty()) << dir;
  double seconds = 0;
  for (const auto& r : rows) seconds += std::stod(r.back());
  f.epochs = rows.empty() ? 0 : std::stoi(rows.back().front());
  f.minutes = seconds / 60;
  return f;
}

// cv_summary.md as scripts/cross_validate.sh writes it, from the folds' files.
std::string summary_of(const std::vector<Fold>& folds, const std::string& options) {
  std::string s = "# Cross-validation of configs/ginnet_cornell75.yaml (5 folds, split seed 1)\n\n";
  if (!options.empty()) s += "grasp train options: " + options + "\n\n";
  s += "| fold | test images | correct | accuracy | best epoch | epochs run | training min |\n";
  s += "|---:|---:|---:|---:|---:|---:|---:|\n";
  double sum = 0, sum2 = 0;
  int c = 0, n = 0;
  for (const Fold& f : folds) {
    const double a = 100.0 * f.correct / f.images;
    s += "| " + std::to_string(f.k) + " | " + std::to_string(f.images) + " | " + std::to_string(f.correct) + " | " +
         format("%.1f %%", a) + " | " + std::to_string(f.best_epoch) + " | " + std::to_string(f.epochs) + " | " +
         format("%.1f", f.minutes) + " |\n";
    sum += a, sum2 += a * a, c += f.correct, n += f.images;
  }
  const double m = static_cast<double>(folds.size()), mean = sum / m;
  const double sd = folds.size() > 1 ? std::sqrt((sum2 - m * mean * mean) / (m - 1)) : 0;
  s += "\n" + std::to_string(folds.size()) + " of 5 folds: mean " + format("%.1f %% +- %.1f %%", mean, sd) +
       " (sample std over folds); pooled " + std::to_string(c) + "/" + std::to_string(n) + " = " +
       format("%.1f %%", 100.0 * c / n) + "\n";
  return s;
}

// The fold numbers cv_summary.md lists in its table.
std::vector<int> claimed_folds(const fs::path& summary) {
  std::stringstream in(slurp(summary));
  std::vector<int> out;
  const std::regex row(R"(^\| ([0-9]+) \| .*)");
  for (std::string line; std::getline(in, line);) {
    std::smatch m;
    if (std::regex_match(line, m, row)) out.push_back(std::stoi(m[1]));
  }
  return out;
}

// Checks one record folder; returns its folds (every fold cv_summary.md claims must be there).
// `sets`: the recipe's --set options beyond data.split (train.select_on=test marks the reference
// protocol); every one also appears in cv_summary.md's options line after --quiet.
std::vector<Fold> check_record(const fs::path& record, const std::vector<std::string>& ids,
                               const std::vector<std::string>& sets = {}) {
  const bool select_on_test = std::find(sets.begin(), sets.end(), "train.select_on=test") != sets.end();
  std::string options;
  for (const auto& s : sets) options += (options.empty() ? "--quiet" : "") + std::string(" --set ") + s;
  const fs::path source = GRASP_SOURCE_DIR;
  const std::vector<int> claimed = claimed_folds(record / "cv_summary.md");
  EXPECT_FALSE(claimed.empty()) << record;
  std::set<std::string> held_out_so_far;
  std::vector<Fold> folds;
  for (int k : claimed) {
    const fs::path fold = record / ("fold" + std::to_string(k));
    SCOPED_TRACE(fold.string());
    EXPECT_TRUE(fs::exists(fold / "test_eval.json")) << "cv_summary.md claims fold " << k;
    if (!fs::exists(fold / "test_eval.json")) continue;
    const std::string spec = "fold:" + std::to_string(k) + "/" + std::to_string(kFolds) + ":1";

    // Trained by the committed recipe, with only the split (and, for the reference protocol, the
    // selection) changed.
    std::vector<std::string> all_sets = {"data.split=" + spec};
    all_sets.insert(all_sets.end(), sets.begin(), sets.end());
    const train::TrainConfig trained = train::load_config(fold / "config.yaml");
    const train::TrainConfig recipe = train::load_config(source / "configs/ginnet_cornell75.yaml", all_sets);
    EXPECT_EQ(train::to_yaml(trained), train::to_yaml(recipe));

    // Its split file is the spec's split; validation came from the training side only, or (the
    // reference protocol) was the test split itself and says so.
    const data::Split expected = data::make_split(ids, spec);
    const data::Split written = data::make_split(ids, "ids:" + (fold / "split.txt").string());
    EXPECT_EQ(id_set(ids, written.test), id_set(ids, expected.test));
    const std::set<std::string> val = read_ids(fold / "val_ids.txt");
    if (select_on_test) {
      EXPECT_EQ(val, id_set(ids, expected.test));
      EXPECT_EQ(id_set(ids, written.train), id_set(ids, expected.train));
      EXPECT_NE(slurp(fold / "test_eval.md").find("selected on TEST: reference protocol"), std::string::npos);
      EXPECT_NE(slurp(fold / "val_ids.txt").find("reference protocol"), std::string::npos);
    } else {
      std::set<std::string> train_and_val = id_set(ids, written.train);
      EXPECT_FALSE(val.empty());
      for (const auto& id : val) EXPECT_TRUE(train_and_val.insert(id).second) << id << " both trains and validates";
      EXPECT_EQ(train_and_val, id_set(ids, expected.train));
      EXPECT_NE(slurp(fold / "test_eval.md").find("best (selected on val)"), std::string::npos);
    }

    // The held-out evaluation covers exactly the fold's test images, and its count adds up.
    const nlohmann::json eval = nlohmann::json::parse(slurp(fold / "test_eval.json"));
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
    for (const auto& id : evaluated) EXPECT_TRUE(held_out_so_far.insert(id).second) << id << " held out twice";
    folds.push_back(read_fold(fold, k));
  }
  // Nothing finished is left out of the summary either.
  for (int k = 1; k <= kFolds; ++k)
    if (fs::exists(record / ("fold" + std::to_string(k)) / "test_eval.json"))
      EXPECT_NE(std::find(claimed.begin(), claimed.end(), k), claimed.end()) << "fold " << k << " not in cv_summary.md";
  EXPECT_EQ(slurp(record / "cv_summary.md"), summary_of(folds, options));
  return folds;
}

std::string fraction_line(const std::vector<Fold>& folds) {
  int c = 0, n = 0;
  double sum = 0, sum2 = 0;
  for (const Fold& f : folds) {
    const double a = 100.0 * f.correct / f.images;
    c += f.correct, n += f.images, sum += a, sum2 += a * a;
  }
  const double m = static_cast<double>(folds.size()), mean = sum / m, sd = std::sqrt((sum2 - m * mean * mean) / (m - 1));
  return std::to_string(c) + "/" + std::to_string(n) + " = " + format("%.1f %% ± %.1f %%", mean, sd);
}

}  // namespace

TEST(CrossValidationRecord, HonestFoldsAreAllPresentAndTheirFiguresRecomputeTheSummaryAndReadme) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR;
  const std::vector<Fold> folds = check_record(source / "docs/results/cv5", ids);
  ASSERT_EQ(folds.size(), 5u) << "the honest record claims all five folds";
  int held_out = 0;
  for (const Fold& f : folds) held_out += f.images;
  EXPECT_EQ(held_out, int(ids.size()));

  // docs/measured.md's headline and per-fold table, and the record's own README.
  const std::string readme = slurp(source / "docs/measured.md");
  const std::string headline = fraction_line(folds);  // "55/75 = 73.3 % ± 8.2 %"
  EXPECT_NE(readme.find("**5-fold cross-validation: " + headline + "**"), std::string::npos) << headline;
  EXPECT_NE(slurp(source / "docs/results/cv5/README.md").find("**" + headline + "**"), std::string::npos) << headline;
  std::string correct = "| held-out correct |", epochs = "| best epoch / epochs run |", minutes = "| training min |";
  int c = 0, n = 0;
  double total_minutes = 0;
  for (const Fold& f : folds) {
    correct += " " + std::to_string(f.correct) + "/" + std::to_string(f.images) + " |";
    epochs += " " + std::to_string(f.best_epoch) + " / " + std::to_string(f.epochs) + " |";
    minutes += " " + format("%.1f", f.minutes) + " |";
    c += f.correct, n += f.images, total_minutes += f.minutes;
  }
  correct += " **" + std::to_string(c) + "/" + std::to_string(n) + "** |";
  minutes += " " + format("%.0f", total_minutes) + " |";
  EXPECT_NE(readme.find(correct), std::string::npos) << correct;
  EXPECT_NE(readme.find(epochs + " |"), std::string::npos) << epochs;
  EXPECT_NE(readme.find(minutes), std::string::npos) << minutes;
}

TEST(CrossValidationRecord, ReferenceProtocolFoldsAreLabelledPresentAndRecomputeTheirFigures) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR;
  const std::vector<Fold> folds = check_record(source / "docs/results/cv5_reference_protocol", ids, {"train.select_on=test"});
  ASSERT_GE(folds.size(), 3u);
  // docs/measured.md: "scores 13/15, 14/15 and 13/15 on folds 1-3 (**40/45 = 88.9 % ± 3.8 %**".
  std::string scores;
  for (size_t i = 0; i < folds.size(); ++i)
    scores += (i == 0 ? "" : i + 1 == folds.size() ? " and " : ", ") + std::to_string(folds[i].correct) + "/" +
              std::to_string(folds[i].images);
  const std::string readme = slurp(source / "docs/measured.md");
  EXPECT_NE(readme.find("scores " + scores + " on folds 1-" + std::to_string(folds.size()) + " (**" +
                        fraction_line(folds) + "**"),
            std::string::npos)
      << scores << " " << fraction_line(folds);
}

// docs/results/cv5_bf16: fold 1 trained with train.precision=bf16 (issue 22's accuracy parity), by
// the committed recipe on its own split, and its README's comparison line recomputed from the files.
TEST(CrossValidationRecord, Bf16FoldIsTheRecipeInBf16AndItsComparisonRecomputes) {
  GRASP_SHARED_FILE(root, "data/cornell");
  const std::vector<std::string> ids = data::CornellDataset(root).ids();
  const fs::path source = GRASP_SOURCE_DIR;
  const std::vector<Fold> folds = check_record(source / "docs/results/cv5_bf16", ids, {"train.precision=bf16"});
  ASSERT_FALSE(folds.empty());
  ASSERT_EQ(folds[0].k, 1);
  const Fold fp32 = read_fold(source / "docs/results/cv5/fold1", 1);
  const Fold& bf16 = folds[0];
  const std::string line = "bf16 " + std::to_string(bf16.correct) + "/" + std::to_string(bf16.images) +
                           " (best epoch " + std::to_string(bf16.best_epoch) + " of " + std::to_string(bf16.epochs) +
                           "), fp32 record " + std::to_string(fp32.correct) + "/" + std::to_string(fp32.images) +
                           " (best epoch " + std::to_string(fp32.best_epoch) + " of " + std::to_string(fp32.epochs) + ")";
  EXPECT_NE(slurp(source / "docs/results/cv5_bf16/README.md").find(line), std::string::npos) << line;
}
