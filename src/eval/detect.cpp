// detect_grasps: peak_local_max on the quality map, grasp parameters read at each peak.
#include "eval/detect.h"

namespace grasp::eval {

std::vector<Grasp> detect_grasps(const Map& q, const Map& angle, const Map& width, const DetectOptions& opts) {
  GRASP_CHECK(q.same_shape(angle) && q.same_shape(width), "detect_grasps: expected q, angle, width of one shape, got [",
              q.rows, ", ", q.cols, "], [", angle.rows, ", ", angle.cols, "], [", width.rows, ", ", width.cols, "]");
  std::vector<Grasp> grasps;
  for (const Peak& p : peak_local_max(q, opts.peaks)) {
    Grasp g;
    g.center = {double(p.r), double(p.c)};
    g.angle = angle.at(p.r, p.c);
    g.length = width.at(p.r, p.c);
    g.width = g.length * opts.width_ratio;
    g.quality = p.value;
    grasps.push_back(g);
  }
  return grasps;
}

}  // namespace grasp::eval
