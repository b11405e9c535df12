// Pseudo-labels from a model's confident grasps.
#include "eval/pseudo_label.h"

namespace grasp::eval {

std::vector<GraspRect> pseudo_label_image(nn::GraspModel& model, const cv::Mat& rgb, const cv::Mat& depth,
                                          const PseudoLabelOptions& options) {
  const PredictResult p = predict_framed(model, rgb, depth, options.framing, options.detect);
  std::vector<GraspRect> rects;
  for (const Grasp& g : p.grasps) rects.push_back(g.to_rect());  // detection keeps only peaks above the threshold
  return rects;
}

}  // namespace grasp::eval
