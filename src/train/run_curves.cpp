// Reading metrics.csv back and drawing several runs' curves together.
#include "train/run_curves.h"

#include <algorithm>
#include <charconv>
#include <fstream>
#include <sstream>

#include "common/check.h"
#include "train/curves.h"

namespace grasp::train {

namespace {
std::vector<std::string> split_cells(const std::string& line) {
  std::vector<std::string> cells;
  std::string cell;
  std::istringstream in(line);
  while (std::getline(in, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

// Distinct, readable line colours (BGR) for up to six runs, then repeating.
std::array<int, 3> run_colour(size_t i) {
  static const std::array<int, 3> colours[] = {{180, 90, 20}, {30, 110, 230}, {60, 160, 60},
                                               {160, 40, 160}, {40, 40, 200}, {120, 120, 120}};
  return colours[i % (sizeof colours / sizeof colours[0])];
}
}  // namespace

RunMetrics read_metrics_csv(const std::filesystem::path& file_or_run, std::string label) {
  const std::filesystem::path file =
      std::filesystem::is_directory(file_or_run) ? file_or_run / "metrics.csv" : file_or_run;
  std::ifstream in(file);
  GRASP_CHECK(in.good(), "curves: cannot read ", file.string(), " (expected a run folder or its metrics.csv)");
  RunMetrics run;
  run.label = label.empty() ? (std::filesystem::is_directory(file_or_run) ? file_or_run.filename().string()
                                                                          : file.parent_path().filename().string())
                            : std::move(label);
  std::string line;
  GRASP_CHECK(static_cast<bool>(std::getline(in, line)), file.string(), ": empty file, expected a metrics.csv header");
  if (!line.empty() && line.back() == '\r') line.pop_back();
  run.columns = split_cells(line);
  GRASP_CHECK(std::find(run.columns.begin(), run.columns.end(), "epoch") != run.columns.end(), file.string(),
              " line 1: expected a metrics.csv header with an 'epoch' column, got '", line, "'");
  for (int number = 2; std::getline(in, line); ++number) {
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_cells(line);
    GRASP_CHECK(cells.size() == run.columns.size(), file.string(), " line ", number, ": expected ", run.columns.size(),
                " cells as the header has, got ", cells.size());
    EpochMetrics m;
    for (size_t c = 0; c < cells.size(); ++c) {
      if (cells[c].empty()) continue;
      double v = 0;
      const char* end = cells[c].data() + cells[c].size();
      const auto [ptr, ec] = std::from_chars(cells[c].data(), end, v);
      GRASP_CHECK(ec == std::errc() && ptr == end, file.string(), " line ", number, ", column '", run.columns[c],
                  "': expected a number, got '", cells[c], "'");
      const std::string& name = run.columns[c];
      if (name == "epoch") m.epoch = static_cast<int>(v) - 1;  // metrics.csv counts from 1
      else if (name == "step") m.step = static_cast<long>(v);
      else if (name == "lr") m.lr = v;
      else if (name == "images_per_s") m.images_per_s = v;
      else if (name == "seconds") m.seconds = v;
      m.values[name] = v;
    }
    run.epochs.push_back(std::move(m));
  }
  GRASP_CHECK(!run.epochs.empty(), file.string(), ": a header but no epoch rows");
  return run;
}

void draw_run_comparison(const std::vector<RunMetrics>& runs, const std::vector<std::string>& metrics,
                         const std::filesystem::path& png) {
  GRASP_CHECK(!runs.empty() && !metrics.empty(), "curves: expected at least one run and one metric");
  MetricSchema schema;
  std::vector<EpochMetrics> merged;
  for (size_t p = 0; p < metrics.size(); ++p) {
    const std::string& name = metrics[p];
    CurvePanel panel{name, name.find("loss") != std::string::npos};
    if (name.find("accuracy") != std::string::npos) panel.y_min = 0, panel.y_max = 1;
    schema.panels.push_back(panel);
    for (size_t r = 0; r < runs.size(); ++r) {
      const RunMetrics& run = runs[r];
      if (std::find(run.columns.begin(), run.columns.end(), name) == run.columns.end()) {
        std::string have;
        for (const auto& c : run.columns) have += (have.empty() ? "" : ", ") + c;
        GRASP_FAIL("curves: run '", run.label, "' has no column '", name, "' (it has: ", have, ")");
      }
      schema.train.push_back({std::to_string(r) + ":" + name, run.label, static_cast<int>(p), run_colour(r)});
    }
  }
  // One history whose values are keyed "<run index>:<metric>"; a run shorter than another is absent there.
  for (size_t r = 0; r < runs.size(); ++r)
    for (const EpochMetrics& m : runs[r].epochs) {
      if (m.epoch < 0) continue;
      if (static_cast<size_t>(m.epoch) >= merged.size()) merged.resize(m.epoch + 1);
      merged[m.epoch].epoch = m.epoch;
      for (const std::string& name : metrics)
        if (m.has(name)) merged[m.epoch].values[std::to_string(r) + ":" + name] = m.get(name);
    }
  draw_curves(schema, merged, png);
}

}  // namespace grasp::train
