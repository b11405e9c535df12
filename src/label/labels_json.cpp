// JSON for rectangles, labels and suggestions, parsed strictly.
#include "label/labels_json.h"

#include <cmath>

#include "common/check.h"

namespace grasp::label {
namespace {

GraspRect rect_from_json(const nlohmann::json& j, const char* kind, size_t index) {
  const auto where = [&] { return str_cat("labels: ", kind, " rectangle ", index + 1, ": "); };
  GRASP_CHECK(j.is_array() && j.size() == 4, where(), "expected 4 corners [[x, y], ...], got ", j.dump().substr(0, 80));
  GraspRect rect;
  for (size_t k = 0; k < 4; ++k) {
    const nlohmann::json& p = j[k];
    GRASP_CHECK(p.is_array() && p.size() == 2 && p[0].is_number() && p[1].is_number(), where(), "corner ", k + 1,
                ": expected [x, y] (two numbers), got ", p.dump().substr(0, 80));
    rect.pts[k] = {p[1].get<double>(), p[0].get<double>()};
  }
  return rect;
}

std::vector<GraspRect> rects_from_json(const nlohmann::json& body, const char* kind) {
  GRASP_CHECK(body.contains(kind) && body[kind].is_array(), "labels: expected \"", kind,
              "\": [rectangles] in the request, got ", body.contains(kind) ? body[kind].type_name() : "no such key");
  GRASP_CHECK(body[kind].size() <= kMaxRectsPerKind, "labels: expected at most ", kMaxRectsPerKind, " ", kind,
              " rectangles, got ", body[kind].size());
  std::vector<GraspRect> rects;
  for (size_t i = 0; i < body[kind].size(); ++i) rects.push_back(rect_from_json(body[kind][i], kind, i));
  return rects;
}

}  // namespace

nlohmann::json rect_to_json(const GraspRect& rect) {
  nlohmann::json j = nlohmann::json::array();
  for (const PointRC& p : rect.pts) j.push_back({p.c, p.r});
  return j;
}

nlohmann::json labels_to_json(const Labels& labels) {
  nlohmann::json j = {{"positive", nlohmann::json::array()}, {"negative", nlohmann::json::array()}};
  for (const GraspRect& r : labels.positive) j["positive"].push_back(rect_to_json(r));
  for (const GraspRect& r : labels.negative) j["negative"].push_back(rect_to_json(r));
  return j;
}

Labels labels_from_json(const std::string& body) {
  const nlohmann::json j = nlohmann::json::parse(body, nullptr, /*allow_exceptions=*/false);
  GRASP_CHECK(!j.is_discarded(), "labels: expected a JSON body, got ", body.size(), " bytes that do not parse");
  GRASP_CHECK(j.is_object(), "labels: expected a JSON object {\"positive\": [...], \"negative\": [...]}, got ",
              j.type_name());
  return {rects_from_json(j, "positive"), rects_from_json(j, "negative")};
}

nlohmann::json grasps_to_json(const std::vector<Grasp>& grasps) {
  nlohmann::json list = nlohmann::json::array();
  for (const Grasp& g : grasps)
    list.push_back({{"corners", rect_to_json(g.to_rect())},
                    {"quality", g.quality},
                    {"angle_deg", g.angle * 180.0 / M_PI},
                    {"opening", g.length},
                    {"jaw", g.width},
                    {"center", {g.center.c, g.center.r}}});
  return {{"grasps", list}};
}

}  // namespace grasp::label
