// The cross-validation summary (scripts/cross_validate.sh): per-fold results and their pooled accuracy.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp::eval {

// One finished fold, from OUT/foldK/test_eval.json and metrics.csv.
struct CvFold {
  int fold = 0;             // 1-based
  int images = 0, correct = 0;
  int best_epoch = 0;       // the tested checkpoint's epoch (test_eval.json "epoch"); 0: not recorded
  int epochs = 0;           // epochs run (metrics.csv's last row)
  double minutes = 0;       // training minutes (metrics.csv seconds, validation excluded)
};

// The folds 1..folds of OUT that have test_eval.json (the others are left out). Throws naming the
// file when one is malformed.
std::vector<CvFold> read_cv_folds(const std::filesystem::path& out, int folds);

struct CvSummaryInfo {
  std::string config;   // the config file the folds trained
  int folds = 0;
  int split_seed = 1;
  std::string options;  // grasp train options beyond the fold's split ("" for none)
};

// cv_summary.md: the table of folds, the mean +- sample std over folds (n/a for one), and the pooled
// correct / tested with its Wilson 95 % interval.
std::string cv_summary_markdown(const std::vector<CvFold>& folds, const CvSummaryInfo& info);

}  // namespace grasp::eval
