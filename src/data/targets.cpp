// Rasterising grasp rectangles into the four training target maps.
#include "data/targets.h"

#include <algorithm>
#include <cmath>

#include "common/check.h"
#include "data/polygon.h"

namespace grasp::data {

GraspRect target_region(const GraspRect& rect, TargetRegion region) {
  Grasp g;
  g.center = rect.int_center();
  g.angle = rect.angle();
  if (region == TargetRegion::kCompact) {
    g.length = rect.length() / 3;
    g.width = rect.width();
  } else {
    // The shipped bug: Grasp(center, angle, length / 3, width) bound length/3 to `quality`, the
    // jaw width to `length` and left `width` at its default of 30 px.
    g.length = rect.width();
    g.width = 30;
  }
  return g.to_rect();
}

std::vector<float> draw_targets(const std::vector<GraspRect>& rects, int size, const TargetOptions& options) {
  GRASP_CHECK(size > 0, "draw_targets: expected a positive size, got ", size);
  const double scale = options.width_scale > 0 ? options.width_scale : size / 2.0;
  const size_t plane = static_cast<size_t>(size) * size;
  std::vector<double> pos(plane, 0.0), angle(plane, 0.0), width(plane, 0.0);
  for (const auto& rect : rects) {
    const double a = rect.angle(), len = rect.length();
    for (const auto& [r, c] : rect_pixels(target_region(rect, options.region), size, size)) {
      const size_t i = static_cast<size_t>(r) * size + c;
      pos[i] = 1.0;
      angle[i] = a;
      width[i] = len;
    }
  }
  std::vector<float> out(4 * plane);  // [4, size, size]
  for (size_t i = 0; i < plane; ++i) {
    out[i] = static_cast<float>(pos[i]);
    out[plane + i] = static_cast<float>(std::cos(2 * angle[i]));
    out[2 * plane + i] = static_cast<float>(std::sin(2 * angle[i]));
    out[3 * plane + i] = static_cast<float>(std::clamp(width[i], 0.0, scale) / scale);
  }
  return out;
}

}  // namespace grasp::data
