// Test helper: positive Cornell GT rectangles in the 224 crop frame (stand-in for the data loader).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/grasp.h"

namespace grasp::eval::testing {

// Positive GT rectangles of a Cornell cpos file in the 224 crop frame (REFERENCE.md §4.1 with no
// rotation or zoom): 4 lines "x y" per rectangle -> [round(y), round(x)] with Python's
// round-half-even; rectangles with unparsable/NaN values are skipped; then offset by the crop's
// (-top, -left). A small stand-in for the data pipeline's loader.
inline std::vector<GraspRect> cornell_gt_in_crop(const std::filesystem::path& cpos) {
  std::ifstream in(cpos);
  EXPECT_TRUE(in.good()) << cpos;
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);)
    if (line.find_first_not_of(" \t\r") != std::string::npos) lines.push_back(line);
  std::vector<GraspRect> rects;
  for (size_t i = 0; i + 3 < lines.size(); i += 4) {
    GraspRect r;
    bool ok = true;
    for (size_t k = 0; k < 4; ++k) {
      std::istringstream ls(lines[i + k]);
      std::string xs, ys;
      ls >> xs >> ys;
      char *x_end = nullptr, *y_end = nullptr;
      const double x = std::strtod(xs.c_str(), &x_end), y = std::strtod(ys.c_str(), &y_end);  // parses "NaN" too
      ok = ok && !xs.empty() && !ys.empty() && *x_end == 0 && *y_end == 0 && std::isfinite(x) && std::isfinite(y);
      r.pts[k] = {std::nearbyint(y), std::nearbyint(x)};
    }
    if (ok) rects.push_back(r);
  }
  double sr = 0, sc = 0;
  for (const GraspRect& r : rects)
    for (const PointRC& p : r.pts) sr += p.r, sc += p.c;
  const double n = 4.0 * double(rects.size());
  const long cr = long(std::trunc(sr / n)), cc = long(std::trunc(sc / n));
  const long left = std::max(0L, std::min(cc - 112, 640L - 224)), top = std::max(0L, std::min(cr - 112, 480L - 224));
  for (GraspRect& r : rects)
    for (PointRC& p : r.pts) p.r -= double(top), p.c -= double(left);
  return rects;
}

}  // namespace grasp::eval::testing
