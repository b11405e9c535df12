// The split-ratio sweep's record: one row per (fraction, method, seed) cell, mean +- std over seeds, a plot.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

namespace grasp::eval {

struct SweepCell {
  std::string name;      // fF_METHOD_sS
  double fraction = 0;
  std::string method;    // rginnet | ginnet_rgb | ginnet_rgbd
  int seed = 0;
  int labelled = 0;      // labelled training images (split.txt)
  int correct = 0, images = 0;
  int best_epoch = 0;    // 1-based (the last epoch when no validation selects)
  double minutes = 0;    // training minutes (metrics.csv seconds, validation excluded)
};

// Every finished cell under OUT/cells (a folder with test_eval.json), sorted by fraction, method, seed.
// Throws naming the file for a cell folder whose files are malformed.
std::vector<SweepCell> read_sweep_cells(const std::filesystem::path& out);

// OUT/sweep.csv, OUT/sweep.md (cells, mean +- sample std over seeds per fraction and method, the
// paper's numbers apart) and OUT/sweep.png (accuracy against labelled fraction, a line per method
// with error bars, the paper's RGI-NNet and Mahajan et al. dashed and labelled). Returns sweep.md.
std::string write_sweep_report(const std::filesystem::path& out, const std::vector<SweepCell>& cells);

}  // namespace grasp::eval
