// Reading the cross-validation folds and writing their summary.
#include "eval/cv_report.h"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/check.h"
#include "common/text_file.h"
#include "eval/stats.h"

namespace grasp::eval {

namespace fs = std::filesystem;

std::vector<CvFold> read_cv_folds(const fs::path& out, int folds) {
  std::vector<CvFold> result;
  for (int k = 1; k <= folds; ++k) {
    const fs::path dir = out / ("fold" + std::to_string(k)), eval_file = dir / "test_eval.json";
    if (!fs::exists(eval_file)) continue;
    CvFold f;
    f.fold = k;
    try {
      const auto j = nlohmann::json::parse(read_text_file(eval_file));
      f.images = j.at("images");
      f.correct = j.at("correct");
      f.best_epoch = j.value("epoch", 0);
    } catch (const nlohmann::json::exception& e) {
      GRASP_FAIL(eval_file.string(), ": expected a grasp evaluation with images and correct (", e.what(), ")");
    }
    std::istringstream metrics(read_text_file(dir / "metrics.csv"));
    std::string line;
    std::getline(metrics, line);
    while (std::getline(metrics, line)) {
      if (line.empty()) continue;
      f.epochs = std::stoi(line.substr(0, line.find(',')));
      f.minutes += std::stod(line.substr(line.rfind(',') + 1)) / 60.0;
    }
    result.push_back(f);
  }
  return result;
}

std::string cv_summary_markdown(const std::vector<CvFold>& folds, const CvSummaryInfo& info) {
  char b[512];
  std::string md = "# Cross-validation of " + info.config + " (" + std::to_string(info.folds) + " folds, split seed " +
                   std::to_string(info.split_seed) + ")\n\n";
  if (!info.options.empty()) md += "grasp train options: " + info.options + "\n\n";
  md += "| fold | test images | correct | accuracy | best epoch | epochs run | training min |\n"
        "|---:|---:|---:|---:|---:|---:|---:|\n";
  std::vector<double> acc;
  int correct = 0, images = 0;
  for (const auto& f : folds) {
    const double a = f.images > 0 ? 100.0 * f.correct / f.images : 0;
    std::snprintf(b, sizeof b, "| %d | %d | %d | %.1f %% | %s | %d | %.1f |\n", f.fold, f.images, f.correct, a,
                  f.best_epoch > 0 ? std::to_string(f.best_epoch).c_str() : "-", f.epochs, f.minutes);
    md += b;
    acc.push_back(a);
    correct += f.correct;
    images += f.images;
  }
  if (folds.empty() || images == 0) return md;
  const double sd = stats::sample_sd(acc);
  char spread[32] = "n/a";
  if (!std::isnan(sd)) std::snprintf(spread, sizeof spread, "%.1f %%", sd);
  const stats::Interval ci = stats::wilson(correct, images);
  std::snprintf(b, sizeof b,
                "\n%zu of %d folds: mean %.1f %% +- %s (sample std over folds); pooled %d/%d = %.1f %% (Wilson 95 %% "
                "interval %.1f %% - %.1f %%)\n",
                folds.size(), info.folds, stats::mean(acc), spread, correct, images, 100.0 * correct / images,
                100 * ci.lo, 100 * ci.hi);
  return md + b;
}

}  // namespace grasp::eval
