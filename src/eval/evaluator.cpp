// Per-image evaluation and the result writers (Markdown table, JSON, CSV).
#include "eval/evaluator.h"

#include <cmath>
#include <cstdio>
#include <sstream>

#include "common/safetensors.h"

namespace grasp::eval {

ImageResult evaluate_maps(const std::string& id, const GraspMaps& maps, const std::vector<GraspRect>& gts,
                          const EvalOptions& opts) {
  ImageResult r;
  r.id = id;
  r.grasps = detect_grasps(maps, opts.detect);
  const MatchResult m = match_grasps(r.grasps, gts, opts.metric);
  r.success = m.success;
  r.max_iou = m.max_iou;
  if (m.best_index >= 0) r.grasp = r.grasps[size_t(m.best_index)];
  return r;
}

ImageResult evaluate_image(const std::string& id, const RawOutputs& raw, const std::vector<GraspRect>& gts,
                           const EvalOptions& opts, GraspMaps* maps_out) {
  GraspMaps maps = post_process(raw.pos, raw.cos, raw.sin, raw.width, opts.post);
  ImageResult r = evaluate_maps(id, maps, gts, opts);
  if (maps_out) *maps_out = std::move(maps);
  return r;
}

int EvalResult::correct() const {
  int n = 0;
  for (const ImageResult& r : per_image) n += r.success ? 1 : 0;
  return n;
}

int EvalResult::correct_at(double threshold) const {
  int n = 0;
  for (const ImageResult& r : per_image) n += (r.grasp && r.max_iou > threshold) ? 1 : 0;
  return n;
}

double EvalResult::accuracy() const { return per_image.empty() ? 0.0 : double(correct()) / double(images()); }

double EvalResult::mean_forward_ms() const {
  double s = 0;
  for (const ImageResult& r : per_image) s += r.forward_ms;
  return per_image.empty() ? 0.0 : s / double(per_image.size());
}

double EvalResult::mean_total_ms() const {
  double s = 0;
  for (const ImageResult& r : per_image) s += r.total_ms;
  return per_image.empty() ? 0.0 : s / double(per_image.size());
}

namespace {

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

std::string percent(int num, int den) { return den == 0 ? "n/a" : fixed(100.0 * num / den, 2) + " %"; }

std::string cell(const std::string& s) {  // a Markdown cell: '|' escaped, empty shown as "-"
  if (s.empty()) return "-";
  std::string out;
  for (char ch : s) {
    if (ch == '|') out += '\\';
    out += ch;
  }
  return out;
}

std::string csv_field(const std::string& s) {
  if (s.find_first_of(",\"\n") == std::string::npos) return s;
  std::string out = "\"";
  for (char ch : s) out += ch == '"' ? std::string("\"\"") : std::string(1, ch);
  return out + "\"";
}

// A coordinate that is an integer (a peak pixel) is written as a JSON integer.
nlohmann::json number(double v) {
  if (std::isfinite(v) && v == std::floor(v) && std::abs(v) < 1e15) return static_cast<long long>(v);
  return v;
}

}  // namespace

std::string markdown_table(const std::vector<EvalResult>& results, const std::vector<double>& iou_sweep) {
  std::ostringstream os;
  os << "| checkpoint | dataset | split | images | correct | accuracy | mean forward ms | mean total ms |";
  for (double t : iou_sweep) os << " acc@" << fixed(t, 2) << " |";
  os << "\n|---|---|---|---:|---:|---:|---:|---:|";
  for (size_t i = 0; i < iou_sweep.size(); ++i) os << "---:|";
  os << "\n";
  for (const EvalResult& r : results) {
    os << "| " << cell(r.checkpoint) << " | " << cell(r.dataset) << " | " << cell(r.split) << " | " << r.images()
       << " | " << r.correct() << " | " << percent(r.correct(), r.images()) << " | " << fixed(r.mean_forward_ms(), 2)
       << " | " << fixed(r.mean_total_ms(), 2) << " |";
    for (double t : iou_sweep) os << " " << percent(r.correct_at(t), r.images()) << " |";
    os << "\n";
  }
  return os.str();
}

nlohmann::json to_json(const EvalResult& result) {
  nlohmann::json per_image = nlohmann::json::array();
  for (const ImageResult& r : result.per_image) {
    nlohmann::json g = nullptr;
    if (r.grasp) {
      g = {{"center_rc", {number(r.grasp->center.r), number(r.grasp->center.c)}},
           {"angle", r.grasp->angle},
           {"length", r.grasp->length},
           {"width", r.grasp->width},
           {"quality", r.grasp->quality}};
    }
    per_image.push_back({{"id", r.id}, {"success", r.success}, {"max_iou", r.max_iou}, {"grasp", g}});
    if (!r.warnings.empty()) per_image.back()["warnings"] = r.warnings;
  }
  nlohmann::json j = {{"checkpoint", result.checkpoint},
                      {"dataset", result.dataset},
                      {"split", result.split},
                      {"iou_threshold", result.iou_threshold},
                      {"images", result.images()},
                      {"correct", result.correct()},
                      {"accuracy", result.accuracy()},
                      {"timing", {{"mean_forward_ms", result.mean_forward_ms()}, {"mean_total_ms", result.mean_total_ms()}}},
                      {"per_image", per_image}};
  if (result.epoch > 0) j["epoch"] = result.epoch;  // which epoch of a training run was tested
  return j;
}

void write_json(const std::filesystem::path& path, const std::vector<EvalResult>& results) {
  GRASP_CHECK(!results.empty(), "write_json: expected at least one result for ", path.string(), ", got none");
  nlohmann::json j;
  if (results.size() == 1) {
    j = to_json(results.front());
  } else {
    j = nlohmann::json::array();
    for (const EvalResult& r : results) j.push_back(to_json(r));
  }
  const std::string text = j.dump(2) + "\n";
  write_file_atomic(path, text.data(), text.size());
}

std::string to_csv(const std::vector<EvalResult>& results) {
  std::ostringstream os;
  os.precision(17);
  os << "checkpoint,id,success,max_iou,center_r,center_c,angle,length,width,quality,forward_ms,total_ms\n";
  for (const EvalResult& res : results)
    for (const ImageResult& r : res.per_image) {
      os << csv_field(res.checkpoint) << ',' << csv_field(r.id) << ',' << (r.success ? 1 : 0) << ',' << r.max_iou << ',';
      if (r.grasp)
        os << r.grasp->center.r << ',' << r.grasp->center.c << ',' << r.grasp->angle << ',' << r.grasp->length << ','
           << r.grasp->width << ',' << r.grasp->quality << ',';
      else
        os << ",,,,,,";
      os << r.forward_ms << ',' << r.total_ms << '\n';
    }
  return os.str();
}

void write_csv(const std::filesystem::path& path, const std::vector<EvalResult>& results) {
  const std::string text = to_csv(results);
  write_file_atomic(path, text.data(), text.size());
}

}  // namespace grasp::eval
