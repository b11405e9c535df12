// metrics.csv rows and the JSON of an epoch's metrics (the resume state).
#include "train/metrics.h"

#include <algorithm>
#include <cstdio>

namespace grasp::train {

namespace {
std::string number(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}
const char* kFixed[] = {"epoch", "step", "lr", "images_per_s", "seconds"};
}  // namespace

std::string metrics_csv(const MetricSchema& schema, const std::vector<EpochMetrics>& history) {
  std::string s = "epoch,step,lr";
  for (const auto* group : {&schema.train, &schema.val, &schema.loop})
    for (const auto& m : *group) s += "," + m.name;
  s += ",images_per_s,seconds\n";
  for (const auto& m : history) {
    s += std::to_string(m.epoch + 1) + "," + std::to_string(m.step) + "," + number(m.lr);
    for (const auto* group : {&schema.train, &schema.val, &schema.loop})
      for (const auto& spec : *group) s += "," + (m.has(spec.name) ? number(m.get(spec.name)) : std::string());
    char tail[64];
    std::snprintf(tail, sizeof tail, ",%.3f,%.2f\n", m.images_per_s, m.seconds);
    s += tail;
  }
  return s;
}

std::vector<std::pair<std::string, double>> metrics_row(const MetricSchema& schema, const EpochMetrics& m) {
  std::vector<std::pair<std::string, double>> row = {
      {"epoch", m.epoch + 1}, {"step", static_cast<double>(m.step)}, {"lr", m.lr}};
  for (const auto* group : {&schema.train, &schema.val, &schema.loop})
    for (const auto& spec : *group)
      if (m.has(spec.name)) row.emplace_back(spec.name, m.get(spec.name));
  row.emplace_back("images_per_s", m.images_per_s);
  row.emplace_back("seconds", m.seconds);
  return row;
}

nlohmann::json to_json(const EpochMetrics& m) {
  nlohmann::json j = {{"epoch", m.epoch}, {"step", m.step}, {"lr", m.lr}, {"images_per_s", m.images_per_s},
                      {"seconds", m.seconds}};
  for (const auto& [k, v] : m.values) j[k] = v;
  return j;
}

EpochMetrics epoch_metrics_from_json(const nlohmann::json& j) {
  EpochMetrics m;
  m.epoch = j.at("epoch");
  m.step = j.at("step");
  m.lr = j.at("lr");
  m.images_per_s = j.at("images_per_s");
  m.seconds = j.at("seconds");
  for (const auto& [k, v] : j.items()) {
    if (std::find(std::begin(kFixed), std::end(kFixed), k) != std::end(kFixed) || !v.is_number()) continue;
    m.values[k] = v.get<double>();
  }
  return m;
}

}  // namespace grasp::train
