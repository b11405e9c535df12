// Several runs' metrics.csv read back and drawn in one picture (grasp curves): precision, seed or recipe side by side.
#pragma once
#include <filesystem>
#include <string>
#include <vector>

#include "train/metrics.h"

namespace grasp::train {

struct RunMetrics {
  std::string label;                 // legend text
  std::vector<std::string> columns;  // metrics.csv header, in order
  std::vector<EpochMetrics> epochs;  // values by column name (epoch, step, lr, images_per_s, seconds as fields)
};

// Reads a metrics.csv written by metrics_csv() (or a run folder holding one). Throws naming the file,
// the line and the column for a missing 'epoch' column, a row with the wrong number of cells or a
// cell that is not a number; an empty cell is an absent value.
RunMetrics read_metrics_csv(const std::filesystem::path& file_or_run, std::string label = "");

// One panel per metric (log y for names containing "loss", 0..1 for names containing "accuracy"),
// one line per run. Every metric must be a column of every run; throws naming the run otherwise.
void draw_run_comparison(const std::vector<RunMetrics>& runs, const std::vector<std::string>& metrics,
                         const std::filesystem::path& png);

}  // namespace grasp::train
