// The numbers a training run logs per epoch, declared once per objective: metrics.csv columns, resume state, curves.
#pragma once
#include <array>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

namespace grasp::train {

// One named number: a metrics.csv column, a key of the resume state and (panel >= 0) a curve.
struct MetricSpec {
  std::string name;            // e.g. "loss_pos", "val_psnr"
  std::string legend;          // curve legend, e.g. "pos"
  int panel = -1;              // curves.png panel; -1: not drawn
  std::array<int, 3> bgr = {40, 40, 40};
};

struct CurvePanel {
  std::string title;
  bool log_y = false;
  double y_min = NAN, y_max = NAN;  // NAN: from the data
};

struct MetricSchema {
  std::vector<MetricSpec> train;  // means over the epoch's training images; train[0] is the optimised total
  std::vector<MetricSpec> val;    // from validation; absent on epochs without one
  std::vector<CurvePanel> panels;
  std::vector<MetricSpec> loop;   // counted by the training loop itself each epoch (e.g. nonfinite_skipped)
};

struct EpochMetrics {
  int epoch = 0;  // 0-based
  long step = 0;  // optimizer steps after this epoch
  double lr = 0;
  std::map<std::string, double> values;  // by MetricSpec::name; absent = not measured this epoch
  double images_per_s = 0;
  double seconds = 0;
  bool has(const std::string& name) const { return values.count(name) > 0; }
  double get(const std::string& name, double absent = NAN) const {
    auto it = values.find(name);
    return it == values.end() ? absent : it->second;
  }
};

// "epoch,step,lr,<train names>,<val names>,<loop names>,images_per_s,seconds" and one row per epoch
// (absent: empty cell).
std::string metrics_csv(const MetricSchema& schema, const std::vector<EpochMetrics>& history);
// One epoch's metrics.csv columns with their values, in the file's order (epoch 1-based as there;
// columns absent this epoch left out).
std::vector<std::pair<std::string, double>> metrics_row(const MetricSchema& schema, const EpochMetrics& m);
nlohmann::json to_json(const EpochMetrics& m);
EpochMetrics epoch_metrics_from_json(const nlohmann::json& j);

}  // namespace grasp::train
