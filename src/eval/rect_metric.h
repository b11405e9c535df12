// The Cornell rectangle metric: polygon rasterisation, IoU with an angle gate, success test.
#pragma once
#include <cmath>
#include <vector>

#include "common/grasp.h"

namespace grasp::eval {

struct PixelRC {
  int r = 0;
  int c = 0;
  bool operator==(const PixelRC&) const = default;
};

// Integer pixels of a polygon as skimage.draw.polygon(rows, cols) without `shape`: scans rows
// int(max(0, min r))..ceil(max r) and columns int(max(0, min c))..ceil(max c) (so negative
// coordinates are dropped) and keeps a pixel if it lies inside the polygon or on an edge or
// vertex (O'Rourke's ray crossing with left and right crossings, vertex tolerance 1e-7).
// Row-major order. Throws grasp::Error when the scan box exceeds 1e8 pixels (a broken width map).
std::vector<PixelRC> polygon_pixels(const std::vector<PointRC>& polygon);
std::vector<PixelRC> polygon_pixels(const GraspRect& rect);

// |((a - b + π/2) mod π) - π/2| with a floor modulo: the angle between two undirected axes, [0, π/2].
inline double axis_angle_difference(double a, double b) {
  return std::abs(floor_mod(a - b + M_PI / 2, M_PI) - M_PI / 2);
}

struct MetricOptions {
  double iou_threshold = 0.25;         // success when max IoU > threshold (strict)
  double angle_threshold = M_PI / 6;   // IoU = 0 when the axis angle difference > this
};

// IoU of two rectangles as GraspRectangle.iou: 0 if their angles (GraspRect::angle, from the
// corners) differ by more than angle_threshold; else |A ∩ B| / |A ∪ B| over the rasterised
// pixels; 0 if either rectangle has no pixels.
double rect_iou(const GraspRect& pred, const GraspRect& gt, double angle_threshold = M_PI / 6);

// Highest rect_iou of `pred` over all ground-truth rectangles (0 for none).
double max_iou(const GraspRect& pred, const std::vector<GraspRect>& gts, double angle_threshold = M_PI / 6);

// Outcome for one image's predicted grasps (strongest first).
struct MatchResult {
  bool success = false;  // some grasp has max_iou > iou_threshold
  double max_iou = 0;    // best over all predicted grasps (0 with no grasp)
  int best_index = -1;   // the grasp that reached max_iou (first on ties), -1 with no grasp
};

// calculate_iou_match for top-k: success when any predicted grasp succeeds.
MatchResult match_grasps(const std::vector<Grasp>& preds, const std::vector<GraspRect>& gts,
                         const MetricOptions& opts = {});

}  // namespace grasp::eval
