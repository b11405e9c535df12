// Pseudo-labels from a model's confident grasps, written as Cornell rectangles.
#include "eval/pseudo_label.h"

#include <cstdio>

namespace grasp::eval {

std::vector<GraspRect> pseudo_label_image(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth,
                                          const PseudoLabelOptions& options) {
  const PredictResult p = predict_framed(model, rgb, depth, options.framing, options.detect);
  std::vector<GraspRect> rects;
  for (const Grasp& g : p.grasps) rects.push_back(g.to_rect());  // detection keeps only peaks above the threshold
  return rects;
}

std::string cornell_rect_text(const std::vector<GraspRect>& rects) {
  std::string out;
  char line[64];
  for (const GraspRect& r : rects)
    for (const PointRC& p : r.pts) {
      std::snprintf(line, sizeof line, "%.2f %.2f\n", p.c, p.r);
      out += line;
    }
  return out;
}

}  // namespace grasp::eval
