// Point-in-polygon classification and scanline-free polygon rasterisation over the bounding box.
#include "data/polygon.h"

#include <algorithm>
#include <cmath>

namespace grasp::data {

PointInPolygon classify_point(const std::vector<PointRC>& polygon, double r, double c) {
  // Ray along +x (columns) from the point; count crossings to the right and to the left separately:
  // differing parities mean the point is on an edge.
  constexpr double kVertexEps = 1e-12;
  const size_t n = polygon.size();
  if (n == 0) return PointInPolygon::kOutside;
  unsigned right = 0, left = 0;
  double x1 = polygon[n - 1].c - c, y1 = polygon[n - 1].r - r;
  for (size_t i = 0; i < n; ++i) {
    const double x0 = polygon[i].c - c, y0 = polygon[i].r - r;
    if (-kVertexEps < x0 && x0 < kVertexEps && -kVertexEps < y0 && y0 < kVertexEps) return PointInPolygon::kVertex;
    if ((y0 > 0) != (y1 > 0) && (x0 * y1 - x1 * y0) / (y1 - y0) > 0) ++right;
    if ((y0 < 0) != (y1 < 0) && (x0 * y1 - x1 * y0) / (y1 - y0) < 0) ++left;
    x1 = x0;
    y1 = y0;
  }
  if ((right & 1) != (left & 1)) return PointInPolygon::kEdge;
  return (right & 1) ? PointInPolygon::kInside : PointInPolygon::kOutside;
}

std::vector<std::pair<int, int>> polygon_pixels(const std::vector<PointRC>& polygon, int height, int width) {
  std::vector<std::pair<int, int>> pixels;
  if (polygon.empty()) return pixels;
  double min_r = polygon[0].r, max_r = polygon[0].r, min_c = polygon[0].c, max_c = polygon[0].c;
  for (const auto& p : polygon) {
    min_r = std::min(min_r, p.r), max_r = std::max(max_r, p.r);
    min_c = std::min(min_c, p.c), max_c = std::max(max_c, p.c);
  }
  if (!std::isfinite(min_r + max_r + min_c + max_c)) return pixels;
  const long r0 = static_cast<long>(std::max(0.0, min_r)), c0 = static_cast<long>(std::max(0.0, min_c));
  long r1 = static_cast<long>(std::ceil(max_r)), c1 = static_cast<long>(std::ceil(max_c));
  if (height > 0) r1 = std::min<long>(height - 1, r1);
  if (width > 0) c1 = std::min<long>(width - 1, c1);
  for (long r = r0; r <= r1; ++r)
    for (long c = c0; c <= c1; ++c)
      if (classify_point(polygon, static_cast<double>(r), static_cast<double>(c)) != PointInPolygon::kOutside)
        pixels.emplace_back(static_cast<int>(r), static_cast<int>(c));
  return pixels;
}

std::vector<std::pair<int, int>> rect_pixels(const GraspRect& rect, int height, int width) {
  return polygon_pixels(std::vector<PointRC>(rect.pts.begin(), rect.pts.end()), height, width);
}

}  // namespace grasp::data
