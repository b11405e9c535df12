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
  const bool gaussian = options.quality == TargetQuality::kGaussian;
  for (const auto& rect : rects) {
    const double a = rect.angle(), len = rect.length();
    const GraspRect region = target_region(rect, options.region);
    // Region frame: centre, unit axes along p0->p1 and p1->p2 (row, col), sigma = extent / 4.
    const PointRC o = region.center();
    const double su = std::max(region.length() / 4, 0.5), sv = std::max(region.width() / 4, 0.5);
    const double ur = (region.pts[1].r - region.pts[0].r) / std::max(region.length(), 1e-9);
    const double uc = (region.pts[1].c - region.pts[0].c) / std::max(region.length(), 1e-9);
    for (const auto& [r, c] : rect_pixels(region, size, size)) {
      const size_t i = static_cast<size_t>(r) * size + c;
      double q = 1.0;
      if (gaussian) {
        const double dr = r - o.r, dc = c - o.c;
        const double u = dr * ur + dc * uc, v = -dr * uc + dc * ur;
        q = std::exp(-0.5 * (u * u / (su * su) + v * v / (sv * sv)));
        if (q <= pos[i]) continue;  // an overlapping rectangle is nearer its centre here
      }
      pos[i] = q;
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
