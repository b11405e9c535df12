// Runs scripts/cross_validate.sh on a tiny synthetic dataset: per-fold runs, the summary, resuming.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <nlohmann/json.hpp>
#include <string>

#include "support/cli_run.h"

namespace {

namespace fs = std::filesystem;

using grasp::testing::CliRun;
using grasp::testing::Scratch;
using grasp::testing::slurp;

// `bash scripts/cross_validate.sh ARGS` with this build's grasp, output captured in `s`.
CliRun run_cv(const Scratch& s, const std::string& args) {
  return grasp::testing::run_command(s, std::string("GRASP=") + GRASP_BINARY + " bash " + GRASP_SOURCE_DIR +
                                            "/scripts/cross_validate.sh " + args);
}

int correct_of(const fs::path& test_eval_json) {
  std::ifstream in(test_eval_json);
  return nlohmann::json::parse(in).at("correct").get<int>();
}

}  // namespace

TEST(CrossValidateScript, RunsFoldsSummarisesAndSkipsFinishedFolds) {
  const Scratch s("cross_validate");
  const fs::path data = s.dir / "data", out = s.dir / "cv", cfg = s.dir / "tiny.yaml";
  ASSERT_EQ(grasp::testing::run_grasp(s, "synth --out " + data.string() + " --n 6 --seed 3").code, 0);
  std::ofstream(cfg) << "model: {arch: ginnet, channel_size: 4}\n"
                        "data: {root: '" << data.string() << "', dataset: synthetic, output_size: 64, val_fraction: 0.25}\n"
                        "train: {epochs: 2, batch_size: 2, steps_per_epoch: 2, seed: 1}\n";

  // Folds 1 and 2 of 3: two runs, a two-row summary.
  const CliRun first = run_cv(s, cfg.string() + " " + out.string() + " 3 1 2 -- --quiet");
  ASSERT_EQ(first.code, 0) << first.out << first.err;
  for (int k : {1, 2}) ASSERT_TRUE(fs::exists(out / ("fold" + std::to_string(k)) / "test_eval.json")) << k;
  EXPECT_FALSE(fs::exists(out / "fold3"));
  EXPECT_NE(first.out.find("2 of 3 folds"), std::string::npos) << first.out;
  EXPECT_NE(first.out.find("grasp train options: --quiet\n"), std::string::npos) << first.out;
  // Each fold of 6 images holds out 2; its row: fold, 2 images, its correct count and accuracy, a
  // best epoch, the 2 epochs it ran (metrics.csv) and its training minutes.
  for (int k : {1, 2}) {
    const int c = correct_of(out / ("fold" + std::to_string(k)) / "test_eval.json");
    const std::regex row("\\| " + std::to_string(k) + " \\| 2 \\| " + std::to_string(c) + " \\| " +
                         std::to_string(50 * c) + "\\.0 % \\| [12] \\| 2 \\| [0-9]+\\.[0-9] \\|\n");
    EXPECT_TRUE(std::regex_search(first.out, row)) << "fold " << k << "\n" << first.out;
  }

  // The whole 3-fold run again: folds 1 and 2 are skipped (their results kept), fold 3 is trained.
  const auto fold1_eval = slurp(out / "fold1" / "test_eval.json");
  const CliRun all = run_cv(s, cfg.string() + " " + out.string() + " 3 -- --quiet");
  ASSERT_EQ(all.code, 0) << all.out << all.err;
  EXPECT_NE(all.out.find("fold 1/3 already done"), std::string::npos) << all.out;
  EXPECT_NE(all.out.find("fold 2/3 already done"), std::string::npos) << all.out;
  EXPECT_EQ(slurp(out / "fold1" / "test_eval.json"), fold1_eval);
  int pooled = 0;
  for (int k : {1, 2, 3}) pooled += correct_of(out / ("fold" + std::to_string(k)) / "test_eval.json");
  EXPECT_NE(all.out.find("3 of 3 folds"), std::string::npos) << all.out;
  EXPECT_NE(all.out.find("pooled " + std::to_string(pooled) + "/6"), std::string::npos) << all.out;
  // The pooled accuracy's Wilson 95 % interval, from the formula.
  const double z = 1.959963984540054, n = 6, p = pooled / n;
  const double centre = (p + z * z / (2 * n)) / (1 + z * z / n);
  const double half = z / (1 + z * z / n) * std::sqrt(p * (1 - p) / n + z * z / (4 * n * n));
  char wilson[96];
  std::snprintf(wilson, sizeof wilson, "(Wilson 95 %% interval %.1f %% - %.1f %%)\n", 100 * (centre - half),
                100 * (centre + half));
  EXPECT_NE(all.out.find(wilson), std::string::npos) << wilson << "\n" << all.out;
  // Each fold's tested epoch is the one its test_eval.json records.
  for (int k : {1, 2, 3}) {
    std::ifstream in(out / ("fold" + std::to_string(k)) / "test_eval.json");
    const int epoch = nlohmann::json::parse(in).at("epoch").get<int>();
    EXPECT_TRUE(epoch == 1 || epoch == 2) << k;
    EXPECT_NE(all.out.find("| " + std::to_string(k) + " | 2 | "), std::string::npos);
  }
  EXPECT_EQ(slurp(out / "cv_summary.md"), all.out.substr(all.out.find("# Cross-validation")));
}

TEST(CrossValidateScript, UsageAndMissingConfig) {
  const Scratch s("cross_validate_usage");
  const CliRun usage = run_cv(s, "");
  EXPECT_EQ(usage.code, 2);
  EXPECT_NE(usage.out.find("scripts/cross_validate.sh CONFIG OUT_DIR"), std::string::npos) << usage.out;
  const CliRun missing = run_cv(s, (s.dir / "nope.yaml").string() + " " + (s.dir / "cv").string());
  EXPECT_NE(missing.code, 0);
  EXPECT_NE(missing.err.find("nope.yaml not found"), std::string::npos) << missing.err;
}
