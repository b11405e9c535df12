// Grasp detection from filtered maps: peaks of q -> grasps with the map's angle and width.
#pragma once
#include <vector>

#include "common/grasp.h"
#include "eval/peaks.h"
#include "eval/post_process.h"

namespace grasp::eval {

struct DetectOptions {
  PeakOptions peaks;         // min_distance 20, threshold 0.2, top-1 by default
  double width_ratio = 0.5;  // rectangle width = length * ratio (the reference fixes 1/2)
};

// REFERENCE.md §5.2 detect_grasps: one Grasp per peak of q, strongest first; centre = peak (row,
// col), angle = angle[peak], length = width[peak] (px), width = length * width_ratio,
// quality = q[peak]. No peak above the threshold -> empty vector. Maps must share one shape [H, W].
std::vector<Grasp> detect_grasps(const Map& q, const Map& angle, const Map& width, const DetectOptions& opts = {});
inline std::vector<Grasp> detect_grasps(const GraspMaps& maps, const DetectOptions& opts = {}) {
  return detect_grasps(maps.q, maps.angle, maps.width, opts);
}

}  // namespace grasp::eval
