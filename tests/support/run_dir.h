// Test helpers for `grasp train` run directories: metrics.csv rows and the losses that resume must keep.
#pragma once
#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "support/cli_run.h"

namespace grasp::testing {

// metrics.csv rows after the header, split into cells (none when the file is missing).
inline std::vector<std::vector<std::string>> metrics_rows(const std::filesystem::path& run) {
  std::stringstream in(slurp(run / "metrics.csv"));
  std::vector<std::vector<std::string>> rows;
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream row(line);
    for (std::string cell; std::getline(row, cell, ',');) f.push_back(cell);
    rows.push_back(std::move(f));
  }
  return rows;
}

// metrics.csv without its two timing columns (images_per_s, seconds): what must not change on resume.
inline std::string losses_of(const std::filesystem::path& run) {
  std::stringstream in(slurp(run / "metrics.csv"));
  std::string out, line;
  while (std::getline(in, line)) {
    for (int k = 0; k < 2; ++k) line = line.substr(0, line.rfind(','));
    out += line + "\n";
  }
  return out;
}

}  // namespace grasp::testing
