// Rectangle metric: skimage-compatible polygon rasterisation and the reference IoU.
#include "eval/rect_metric.h"

#include <algorithm>
#include <limits>

#include "common/check.h"

namespace grasp::eval {

namespace {

// Point classification relative to a polygon (O'Rourke, Computational Geometry in C, ch. 7):
// true when inside, on an edge or on a vertex. xs/ys are the vertex columns/rows.
bool inside_or_on_boundary(const std::vector<double>& xs, const std::vector<double>& ys, double x, double y) {
  constexpr double vertex_eps = 1e-7;
  const size_t n = xs.size();
  unsigned right = 0, left = 0;
  for (size_t i = 0, j = n - 1; i < n; j = i++) {
    const double x0 = xs[i] - x, y0 = ys[i] - y;
    if (std::abs(x0) < vertex_eps && std::abs(y0) < vertex_eps) return true;  // vertex
    const double x1 = xs[j] - x, y1 = ys[j] - y;
    const bool straddles_up = (y0 > 0) != (y1 > 0);
    const bool straddles_down = (y0 < 0) != (y1 < 0);
    if (!straddles_up && !straddles_down) continue;
    const double crossing = (x0 * y1 - x1 * y0) / (y1 - y0);  // ray crossing, relative x
    if (straddles_up && crossing > 0) ++right;
    if (straddles_down && crossing < 0) ++left;
  }
  if (right % 2 != left % 2) return true;  // on an edge
  return right % 2 == 1;                   // inside
}

}  // namespace

std::vector<PixelRC> polygon_pixels(const std::vector<PointRC>& polygon) {
  std::vector<PixelRC> pixels;
  if (polygon.empty()) return pixels;
  std::vector<double> xs, ys;
  double min_r = std::numeric_limits<double>::infinity(), max_r = -min_r, min_c = min_r, max_c = -min_r;
  for (const PointRC& p : polygon) {
    xs.push_back(p.c);
    ys.push_back(p.r);
    min_r = std::min(min_r, p.r), max_r = std::max(max_r, p.r);
    min_c = std::min(min_c, p.c), max_c = std::max(max_c, p.c);
  }
  if (!std::isfinite(min_r) || !std::isfinite(max_r) || !std::isfinite(min_c) || !std::isfinite(max_c)) return pixels;
  const long r0 = long(std::max(0.0, min_r)), r1 = long(std::ceil(max_r));
  const long c0 = long(std::max(0.0, min_c)), c1 = long(std::ceil(max_c));
  constexpr double max_scan = 1e8;  // a 10000 x 10000 px box: far beyond any grasp in a 224 crop
  GRASP_CHECK(double(std::max(0L, r1 - r0 + 1)) * double(std::max(0L, c1 - c0 + 1)) <= max_scan,
              "polygon_pixels: expected a polygon within 1e8 scanned pixels, got rows ", r0, "..", r1, ", cols ", c0,
              "..", c1);
  for (long r = r0; r <= r1; ++r)
    for (long c = c0; c <= c1; ++c)
      if (inside_or_on_boundary(xs, ys, double(c), double(r))) pixels.push_back({int(r), int(c)});
  return pixels;
}

std::vector<PixelRC> polygon_pixels(const GraspRect& rect) {
  return polygon_pixels(std::vector<PointRC>(rect.pts.begin(), rect.pts.end()));
}

double rect_iou(const GraspRect& pred, const GraspRect& gt, double angle_threshold) {
  if (axis_angle_difference(pred.angle(), gt.angle()) > angle_threshold) return 0.0;
  const std::vector<PixelRC> a = polygon_pixels(pred), b = polygon_pixels(gt);
  if (a.empty() || b.empty()) return 0.0;
  // Both lists are in row-major order, so a merge counts the intersection.
  const auto before = [](const PixelRC& p, const PixelRC& q) { return p.r != q.r ? p.r < q.r : p.c < q.c; };
  size_t i = 0, j = 0, common = 0;
  while (i < a.size() && j < b.size()) {
    if (a[i] == b[j]) ++common, ++i, ++j;
    else if (before(a[i], b[j])) ++i;
    else ++j;
  }
  const size_t united = a.size() + b.size() - common;
  return united == 0 ? 0.0 : double(common) / double(united);
}

double max_iou(const GraspRect& pred, const std::vector<GraspRect>& gts, double angle_threshold) {
  double best = 0;
  for (const GraspRect& gt : gts) best = std::max(best, rect_iou(pred, gt, angle_threshold));
  return best;
}

MatchResult match_grasps(const std::vector<Grasp>& preds, const std::vector<GraspRect>& gts, const MetricOptions& opts) {
  MatchResult m;
  for (size_t k = 0; k < preds.size(); ++k) {
    const double iou = max_iou(preds[k].to_rect(), gts, opts.angle_threshold);
    if (m.best_index < 0 || iou > m.max_iou) m.max_iou = iou, m.best_index = int(k);
    if (iou > opts.iou_threshold) m.success = true;
  }
  return m;
}

}  // namespace grasp::eval
