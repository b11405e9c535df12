// The JSON `grasp label`'s page and its HTTP API speak: rectangles as four [x, y] corners (column, row),
// an image's labels, the model's suggested grasps.
#pragma once
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/grasp.h"
#include "label/label_store.h"

namespace grasp::label {

// [[x0, y0], [x1, y1], [x2, y2], [x3, y3]] in GraspRect's corner order.
nlohmann::json rect_to_json(const GraspRect& rect);

// {"positive": [rect, ...], "negative": [rect, ...]}.
nlohmann::json labels_to_json(const Labels& labels);

// Parses a request body {"positive": [...], "negative": [...]} (both required). Throws grasp::Error
// saying what was expected and what was found (not JSON, a missing key, a corner that is not two numbers...).
Labels labels_from_json(const std::string& body);

// {"grasps": [{"corners": rect, "quality", "angle_deg", "opening", "jaw", "center": [x, y]}, ...]}, strongest first.
nlohmann::json grasps_to_json(const std::vector<Grasp>& grasps);

}  // namespace grasp::label
